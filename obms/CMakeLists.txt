# Filled in by the obms layer.
# obms/store (issue 6, store helper) builds the obms_store library.
add_subdirectory(store)

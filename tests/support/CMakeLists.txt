# Shared test helpers (issue 12). temp_dir.hpp and eventually.hpp are header
# only; alloc_counter.cpp replaces the global operator new, so it is an object
# library that only the allocation-counting test binaries link.
add_library(obms_test_alloc_counter OBJECT alloc_counter.cpp)
target_include_directories(obms_test_alloc_counter PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(obms_test_alloc_counter PRIVATE obms_warnings)

# The helpers' own tests (their own binary: the counting operator new).
obms_test(test_support SOURCES test_support.cpp DEPS obms_test_alloc_counter)

# A TCP proxy that delays or black-holes a link (issue 15), for the link tests.
add_library(obms_test_tcp_proxy STATIC tcp_proxy.cpp)
target_include_directories(obms_test_tcp_proxy PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(obms_test_tcp_proxy PUBLIC obms_asio PRIVATE obms_warnings)

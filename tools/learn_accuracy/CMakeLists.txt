# learn_accuracy: Mackey-Glass t+85 and the UCI wall-following data.
obms_executable(learn_accuracy SOURCES main.cpp DEPS obms_learn CLI11::CLI11 nlohmann_json::nlohmann_json)
# Default data folder: shared/ beside the repository (as in CI and on the dev machine).
target_compile_definitions(learn_accuracy PRIVATE OBMS_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# GCC 12 reports a false "potential null pointer dereference" inside CLI11's
# detail::split (std::string relocation, inlined from the system header) in
# this translation unit; our own code does not dereference nullable pointers.
set_source_files_properties(main.cpp PROPERTIES COMPILE_OPTIONS -Wno-null-dereference)

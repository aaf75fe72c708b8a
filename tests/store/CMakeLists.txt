# Store tests (issue 6). store_crash_writer is the real child process the
# crash test kills; it lands beside the test binaries.
add_executable(store_crash_writer crash_writer.cpp)
set_target_properties(store_crash_writer PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
target_include_directories(store_crash_writer PRIVATE ${PROJECT_SOURCE_DIR})
target_link_libraries(store_crash_writer PRIVATE obms_store obms_warnings)

obms_test(test_store
  SOURCES test_schema.cpp test_store.cpp test_errors.cpp test_crash.cpp test_replay.cpp test_event_detail.cpp test_episode_report.cpp test_frames.cpp
  DEPS obms_store obms_store_replay THREADED)
target_compile_definitions(test_store PRIVATE STORE_CRASH_WRITER="$<TARGET_FILE:store_crash_writer>")
add_dependencies(test_store store_crash_writer)

obms_test(test_store_retrain SOURCES test_retrain.cpp DEPS obms_store_retrain THREADED)
add_dependencies(test_store_retrain obms-store)  # StoreTool tests run build/bin/obms-store

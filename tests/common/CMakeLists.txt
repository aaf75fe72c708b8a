obms_test(test_common SOURCES test_clock.cpp test_result.cpp test_toml_reader.cpp DEPS obms_common)

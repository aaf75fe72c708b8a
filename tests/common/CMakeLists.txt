obms_test(test_common SOURCES test_clock.cpp test_result.cpp test_toml_reader.cpp test_diff_drive.cpp test_private_file.cpp test_text.cpp DEPS obms_common)

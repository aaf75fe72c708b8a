obms_test(test_proto
  SOURCES test_codec.cpp test_auth.cpp test_errors.cpp test_messages.cpp test_client_decode.cpp test_text.cpp
  DEPS obms_proto THREADED)

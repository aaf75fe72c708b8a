# The wire protocol (PROTOCOL.md): codec, typed messages, auth and the client
# library. Knows nothing of obms internals.
obms_library(obms_proto
  SOURCES codec.cpp messages.cpp auth.cpp client.cpp text.cpp
  DEPS obms_common nlohmann_json::nlohmann_json OpenSSL::Crypto Threads::Threads)

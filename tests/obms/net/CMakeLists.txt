# The communication level (obms/net) through the real TCP server.
obms_test(test_obms_server SOURCES test_server.cpp DEPS obms_daemon obms_proto THREADED)
obms_test(test_obms_telemetry_drop SOURCES test_telemetry_drop.cpp DEPS obms_daemon obms_proto THREADED)
# Issue 15: what PROTOCOL.md promises, over TCP (a database for the recording parts).
obms_test(test_obms_protocol_contract SOURCES test_protocol_contract.cpp DEPS obms_daemon obms_proto obms_store THREADED)

# The communication level (obms/net) through the real TCP server.
obms_test(test_obms_server SOURCES test_server.cpp DEPS obms_daemon obms_proto THREADED)
obms_test(test_obms_telemetry_drop SOURCES test_telemetry_drop.cpp DEPS obms_daemon obms_proto THREADED)
# Issue 15: what PROTOCOL.md promises, over TCP (a database for the recording parts).
obms_test(test_obms_protocol_contract SOURCES test_protocol_contract.cpp DEPS obms_daemon obms_proto obms_store THREADED)
# The communication level's parts, alone (no sockets): the lease's one owner,
# the request router, the watchers' queue and decimator, the admission rule,
# the io -> control order on the blackboard.
obms_test(test_obms_net_unit SOURCES test_lease_keeper.cpp test_request_router.cpp test_fanout.cpp test_ordering.cpp test_reply_encoder.cpp test_session_liveness.cpp test_foxglove_base64.cpp DEPS obms_daemon)
# In one unity batch, GCC 12 inlines far enough into Asio's scheduler
# (scheduler.ipp, a system header) to report a false -Wnull-dereference at
# -O2; the separate sources never did. Asio's code, not ours: off for this
# target only.
target_compile_options(test_obms_net_unit PRIVATE -Wno-null-dereference)
# The io side over real TCP: ordering, takeover, floods, the listen rule (issues 26, 27).
obms_test(test_obms_io_contract SOURCES test_io_contract.cpp DEPS obms_daemon obms_proto THREADED)
# Issue 26: the live telemetry and obms-store's MCAP export agree field by field (a real SQLite file between).
obms_test(test_obms_tick_telemetry SOURCES test_tick_telemetry.cpp DEPS obms_daemon obms_store obms_proto)

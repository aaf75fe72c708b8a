obms_test(test_obms_unit SOURCES test_supervisor.cpp test_config.cpp test_control_loop.cpp test_realtime.cpp test_watcher_feed.cpp DEPS obms_daemon obms_hal THREADED)
obms_test(test_obms_lockstep SOURCES test_lockstep.cpp DEPS obms_daemon obms_proto THREADED)
obms_test(test_obms_server SOURCES test_server.cpp DEPS obms_daemon obms_proto THREADED)
obms_test(test_obms_service SOURCES test_service.cpp DEPS obms_proto THREADED)
add_dependencies(test_obms_service obms)
obms_test(test_obms_telemetry_drop SOURCES test_telemetry_drop.cpp DEPS obms_daemon obms_proto THREADED)
obms_test(test_obms_teaching SOURCES test_teaching.cpp DEPS obms_daemon obms_hal THREADED)
# The teaching perturbation through the real obms binary (a child process) over TCP.
obms_test(test_obms_teaching_e2e SOURCES test_teaching_e2e.cpp DEPS obms_experiment obms_store THREADED)
add_dependencies(test_obms_teaching_e2e obms)
obms_test(test_obms_user_mode SOURCES test_user_mode.cpp DEPS obms_daemon obms_proto THREADED)
# Issue 15: what PROTOCOL.md promises, over TCP (a database for the recording parts).
obms_test(test_obms_protocol_contract SOURCES test_protocol_contract.cpp DEPS obms_daemon obms_proto obms_store THREADED)
# Bad links (issue 15): late commands and silent lease holders, through a TCP proxy.
obms_test(test_obms_link SOURCES test_link.cpp test_link_rules.cpp DEPS obms_daemon obms_proto obms_test_tcp_proxy THREADED)
# Odometry (issue 13): the estimator, and pose/odometry_reset over TCP.
obms_test(test_obms_odometry SOURCES test_odometry.cpp test_odometry_e2e.cpp DEPS obms_daemon obms_proto THREADED)

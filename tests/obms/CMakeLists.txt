# Tests mirror obms/ (issue 26): the top-level parts (config, control loop,
# real-time setup, the service) here, the levels in net/, control/ and
# modes/. A binary whose sources test parts of two folders is registered
# here; the others in their folder. The shared fixtures (harness.hpp: a
# supervisor on a FakeRobot; daemon_fixture.hpp: an in-process daemon) stay
# here, used from every level.
obms_test(test_obms_unit SOURCES control/test_supervisor.cpp control/test_episodes.cpp control/test_safety_state.cpp net/test_watcher_feed.cpp test_config.cpp test_config_paths.cpp test_control_loop.cpp test_realtime.cpp DEPS obms_daemon obms_hal THREADED)
obms_test(test_obms_service SOURCES test_service.cpp DEPS obms_proto SQLite::SQLite3 THREADED)
add_dependencies(test_obms_service obms)
# Bad links (issue 15): late commands and silent lease holders, through a TCP
# proxy (net/), and the rules on plain values (control/transit_delay, holder_liveness).
obms_test(test_obms_link SOURCES net/test_link.cpp control/test_link_rules.cpp DEPS obms_daemon obms_proto obms_test_tcp_proxy THREADED)
add_subdirectory(net)
add_subdirectory(control)
add_subdirectory(modes)
# The camera pipeline and [camera] (issue 30).
obms_test(test_obms_camera SOURCES camera/test_camera_pipeline.cpp camera/test_camera_store.cpp DEPS obms_camera obms_daemon PkgConfig::TURBOJPEG THREADED)

# The control level's parts on their own (issue 26): the operator gate, the
# mode machine and the lease copy on a simulated clock, and the worker thread.
obms_test(test_obms_control SOURCES test_operator_gate.cpp test_mode_machine.cpp test_operator_lease.cpp DEPS obms_daemon)
# The [power] rules (issue 30): the monitor on made-up times, the supervisor on the simulated clock.
obms_test(test_obms_power SOURCES test_power.cpp DEPS obms_daemon)
obms_test(test_obms_worker SOURCES test_worker.cpp DEPS obms_daemon THREADED)
obms_test(test_obms_lockstep SOURCES test_lockstep.cpp DEPS obms_daemon obms_proto THREADED)
# Odometry (issue 13): the estimator, and pose/odometry_reset over TCP.
obms_test(test_obms_odometry SOURCES test_odometry.cpp test_odometry_e2e.cpp DEPS obms_daemon obms_proto THREADED)

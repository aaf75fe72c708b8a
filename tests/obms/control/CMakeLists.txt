# The control level's parts on their own (issue 26): the operator gate, the
# mode machine and the lease copy on a simulated clock, and the worker thread.
obms_test(test_obms_control SOURCES test_operator_gate.cpp test_mode_machine.cpp test_operator_lease.cpp DEPS obms_daemon)
obms_test(test_obms_worker SOURCES test_worker.cpp DEPS obms_daemon THREADED)

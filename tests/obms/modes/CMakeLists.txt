# The execution level (obms/modes): the teaching perturbation and a user mode.
obms_test(test_obms_teaching SOURCES test_teaching.cpp DEPS obms_daemon obms_hal THREADED)
# The teaching perturbation through the real obms binary (a child process) over TCP.
obms_test(test_obms_teaching_e2e SOURCES test_teaching_e2e.cpp DEPS obms_experiment obms_store THREADED)
add_dependencies(test_obms_teaching_e2e obms)
obms_test(test_obms_user_mode SOURCES test_user_mode.cpp DEPS obms_daemon obms_proto THREADED)
# The learner's stop output (issue 28): a held stop taught at a scene commands zero there.
obms_test(test_obms_stop_output SOURCES test_stop_output.cpp DEPS obms_daemon)

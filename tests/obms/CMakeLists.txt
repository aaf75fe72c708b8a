obms_test(test_obms_unit SOURCES test_supervisor.cpp DEPS obms_daemon obms_hal)
obms_test(test_obms_lockstep SOURCES test_lockstep.cpp DEPS obms_daemon obms_proto)

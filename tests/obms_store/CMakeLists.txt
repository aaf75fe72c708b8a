# The store integrated in obms (issue 6): sessions, replay, retrain and store
# faults over the real TCP protocol, bad databases against the real binary.
obms_test(test_obms_store SOURCES test_recording.cpp test_bad_db.cpp DEPS obms_daemon obms_proto obms_store THREADED)
add_dependencies(test_obms_store obms)

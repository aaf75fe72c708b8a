# obms --hal serial end to end: the real obms binary on the real board
# protocol over ptys served by board-emu, operators over real TCP. Real time
# by necessity (two processes): labelled e2e, generous tolerances, no timing
# asserts. Also the start-up errors of the [hal] settings through the binary.
obms_test(test_obms_serial SOURCES test_obms_serial.cpp DEPS obms_proto TIMEOUT 120 LABELS e2e THREADED)
add_dependencies(test_obms_serial obms board-emu)

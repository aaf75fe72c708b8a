# The abuse campaign's short run (scripts/abuse --short, issue 27) against
# the obms of this build: a baseline, then every attack for a 3 s window
# (mqtt-garbage 8 s), about a minute in all. RUN_SERIAL: it judges obms's CPU
# share and the operator's time to welcome, which other tests running beside
# it would distort.
#
# OBMS_ABUSE_EXPECT_FAIL lists the attacks that fail on main as of
# 2026-12-25 (7d1ee41; figures in docs/campaigns.md, "The abuse campaign"):
# their failure is reported as xfail and does not fail the test.
# Take an attack off the list once its fix is merged (the run then prints
# XPASS for it); the test then fails if the attack hurts obms again.
set(OBMS_ABUSE_EXPECT_FAIL "accept-flood,pre-hello-flood,token-matrix,name-injection,silent-websocket"
    CACHE STRING "abuse attacks expected to fail (comma-separated; empty = all must pass)")
add_test(NAME abuse_short
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/abuse --short --build ${CMAKE_BINARY_DIR} --obms $<TARGET_FILE:obms>
                 --expect-fail "${OBMS_ABUSE_EXPECT_FAIL}")
set_tests_properties(abuse_short PROPERTIES LABELS "abuse" TIMEOUT 300 RUN_SERIAL TRUE)

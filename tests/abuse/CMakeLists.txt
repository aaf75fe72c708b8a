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
# All of them are fixed (issue 27): the list is empty, so every attack must pass.
set(OBMS_ABUSE_EXPECT_FAIL ""
    CACHE STRING "abuse attacks expected to fail (comma-separated; empty = all must pass)")
# bridge-flood: scripts/bench-bridge-flood's attacker (60 WebSocket clients x
# 10,000 subscriptions that never read) against the campaign's obms.
add_test(NAME abuse_short
         COMMAND ${PROJECT_SOURCE_DIR}/scripts/abuse --short --build ${CMAKE_BINARY_DIR} --obms $<TARGET_FILE:obms>
                 --expect-fail "${OBMS_ABUSE_EXPECT_FAIL}"
                 --bridge-flood-cmd "${PROJECT_SOURCE_DIR}/scripts/bench-bridge-flood --attacker $OBMS_ABUSE_FOXGLOVE_PORT 60 10000")
set_tests_properties(abuse_short PROPERTIES LABELS "abuse" TIMEOUT 300 RUN_SERIAL TRUE)

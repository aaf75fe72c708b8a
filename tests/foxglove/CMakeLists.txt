# Interop with the published Foxglove client (@foxglove/ws-protocol over ws,
# ajv for the schemas): a node script against a real obms. scripts/test
# installs node and runs `npm ci` here; without them this test fails and
# says so rather than passing unseen.
find_program(OBMS_NODE node)
if(OBMS_NODE)
  add_test(NAME foxglove_bridge_interop
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/bridge_test.js $<TARGET_FILE:obms> ${PROJECT_SOURCE_DIR})
else()
  add_test(NAME foxglove_bridge_interop
           COMMAND ${CMAKE_COMMAND} -E echo "node is not installed: scripts/test installs it (nodejs, npm)")
  set_tests_properties(foxglove_bridge_interop PROPERTIES WILL_FAIL FALSE PASS_REGULAR_EXPRESSION "^$")
endif()
set_tests_properties(foxglove_bridge_interop PROPERTIES LABELS "interop" TIMEOUT 120)

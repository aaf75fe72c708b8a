# Interop with published Foxglove parts: the WebSocket client
# (@foxglove/ws-protocol over ws, ajv for the schemas) against a real obms,
# the MCAP reader (@mcap/core) on obms-store's export of a real session,
# and the built-in web monitor in headless Chromium (Debian's package). scripts/test installs node and runs `npm ci` here; without node
# these tests fail and say so rather than passing unseen. limits_test.js: what
# one watcher can make obms do (issue 27): caps, a flood, idle clients.
find_program(OBMS_NODE node)
if(OBMS_NODE)
  add_test(NAME foxglove_bridge_interop
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/bridge_test.js $<TARGET_FILE:obms> ${PROJECT_SOURCE_DIR})
  add_test(NAME foxglove_bridge_limits
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/limits_test.js $<TARGET_FILE:obms> ${PROJECT_SOURCE_DIR})
  add_test(NAME web_monitor_chromium
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/web_test.js $<TARGET_FILE:obms> ${PROJECT_SOURCE_DIR})
  add_test(NAME foxglove_mcap_export
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/mcap_test.js $<TARGET_FILE:obms> $<TARGET_FILE:obms-store>
                   ${PROJECT_SOURCE_DIR})
  # The ros2 profile, decoded with @foxglove/rosmsg2-serialization.
  add_test(NAME foxglove_mcap_ros2_export
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/mcap_ros2_test.js $<TARGET_FILE:obms> $<TARGET_FILE:obms-store>
                   ${PROJECT_SOURCE_DIR})
else()
  foreach(name foxglove_bridge_interop foxglove_bridge_limits foxglove_mcap_export foxglove_mcap_ros2_export web_monitor_chromium)
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E false)
    message(WARNING "node is not installed: ${name} will fail (scripts/test installs nodejs and npm)")
  endforeach()
endif()
set_tests_properties(foxglove_bridge_interop foxglove_bridge_limits foxglove_mcap_export foxglove_mcap_ros2_export web_monitor_chromium PROPERTIES LABELS "interop" TIMEOUT 120)

# The fleet path against a real mosquitto (Debian's) with the published
# `mqtt` client from npm and rcss fleet. scripts/test installs mosquitto and
# node and runs `npm ci` here; without node this test fails and says so.
find_program(OBMS_NODE node)
if(OBMS_NODE)
  add_test(NAME fleet_mqtt_interop
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/fleet_test.js $<TARGET_FILE:obms> $<TARGET_FILE:rcss>
                   ${PROJECT_SOURCE_DIR})
  # The reconnect backoff against fake brokers that misbehave (no mosquitto).
  add_test(NAME fleet_mqtt_backoff
           COMMAND ${OBMS_NODE} ${CMAKE_CURRENT_SOURCE_DIR}/backoff_test.js $<TARGET_FILE:obms> ${PROJECT_SOURCE_DIR})
else()
  foreach(name fleet_mqtt_interop fleet_mqtt_backoff)
    add_test(NAME ${name} COMMAND ${CMAKE_COMMAND} -E false)
    message(WARNING "node is not installed: ${name} will fail (scripts/test installs nodejs and npm)")
  endforeach()
endif()
set_tests_properties(fleet_mqtt_interop fleet_mqtt_backoff PROPERTIES LABELS "interop" TIMEOUT 180)

# rcss: input library (joystick through a pipe, mapping, scheduler, keyboard,
# terminal on a real pty, config).
obms_test(test_rcss_input
  SOURCES test_joystick.cpp test_evdev.cpp test_teleop_mapping.cpp test_joystick_teleop.cpp
          test_command_scheduler.cpp test_keyboard.cpp test_terminal.cpp test_config.cpp
  DEPS obms_rcss_input)

# The drive loop (recording DriveLink), exit codes, monitor view.
obms_test(test_rcss_drive SOURCES test_drive_loop.cpp test_teach.cpp DEPS obms_rcss)

# End to end: the rcss binary against the real obms binary (sim backend,
# real TCP). Both binaries must be built first.
if(TARGET obms AND TARGET rcss)
  obms_test(test_rcss_e2e SOURCES test_rcss_e2e.cpp e2e_support.cpp DEPS obms_proto TIMEOUT 120 THREADED)
  add_dependencies(test_rcss_e2e obms rcss)
  # rcss teach's test compares its counts with obms-store report's.
  if(TARGET obms-store)
    add_dependencies(test_rcss_e2e obms-store)
  endif()
endif()

# rcss, the remote control and supervision client.
#  obms_rcss_input: joystick reader, teleop mapping, keyboard, terminal,
#                   resend scheduler, user config (no protocol, no sockets);
#                   TeleopMapping is shared with the experiment runner.
obms_library(obms_rcss_input
  SOURCES joystick.cpp teleop_mapping.cpp joystick_teleop.cpp command_scheduler.cpp
          keyboard.cpp terminal.cpp config.cpp
  DEPS obms_common tomlplusplus::tomlplusplus)

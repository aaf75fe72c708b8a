# rcss, the remote control and supervision client.
#  obms_rcss_input: joystick reader, teleop mapping, keyboard, terminal,
#                   resend scheduler, user config (no protocol, no sockets);
#                   TeleopMapping is shared with the experiment runner.
obms_library(obms_rcss_input
  SOURCES joystick.cpp evdev.cpp teleop_mapping.cpp joystick_teleop.cpp command_scheduler.cpp
          keyboard.cpp terminal.cpp config.cpp teach_buttons.cpp
  DEPS obms_common tomlplusplus::tomlplusplus)

#  obms_rcss: the protocol side (link, drive loop, monitor view).
obms_library(obms_rcss
  SOURCES exit_codes.cpp link.cpp drive.cpp drive_sources.cpp monitor.cpp fleet.cpp teach.cpp
  DEPS obms_rcss_input obms_proto PkgConfig::MOSQUITTO)

obms_executable(rcss SOURCES main.cpp DEPS obms_rcss CLI11::CLI11)

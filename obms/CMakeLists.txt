# The daemon's levels (DESIGN.md, obms/README.md): communication (net/),
# management and supervision (control/), execution (modes/), the blackboard
# between them; the software interface is hal/ and the database store/.
# What the Foxglove bridge publishes (channels, schemas, messages), shared by
# the live bridge and obms-store's MCAP export.
obms_library(obms_foxglove
  SOURCES net/foxglove_channels.cpp
  DEPS obms_proto obms_sim obms_hal)

obms_library(obms_daemon
  SOURCES config.cpp blackboard.cpp learner.cpp control_loop.cpp realtime.cpp backends.cpp notify.cpp daemon.cpp
          net/server.cpp net/session.cpp net/handshake.cpp net/link_rules.cpp net/request_decoder.cpp net/telemetry_encoder.cpp net/foxglove_ops.cpp net/foxglove_bridge.cpp
          control/request_table.cpp control/supervisor.cpp control/supervisor_commands.cpp control/mode_machine.cpp
          control/operator_gate.cpp control/odometry.cpp control/transit_delay.cpp control/limits.cpp control/worker.cpp control/recording.cpp
          modes/teleop_mode.cpp modes/autonomous_mode.cpp modes/replay_mode.cpp modes/registry.cpp modes/perturbation.cpp
  DEPS obms_foxglove obms_proto obms_store_retrain obms_store obms_hal obms_hal_sim obms_hal_config obms_hal_boards obms_learn obms_common obms_asio spdlog::spdlog
       tomlplusplus::tomlplusplus PkgConfig::SYSTEMD Threads::Threads)

obms_executable(obms SOURCES main.cpp DEPS obms_daemon obms_store CLI11::CLI11)

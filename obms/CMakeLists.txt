# The daemon's levels (DESIGN.md): communication (server), management
# (supervisor), execution (modes), the blackboard between them.
obms_library(obms_daemon
  SOURCES config.cpp blackboard.cpp learner.cpp limits.cpp supervisor.cpp control_loop.cpp server.cpp
          backends.cpp notify.cpp daemon.cpp recording.cpp
          modes/teleop_mode.cpp modes/autonomous_mode.cpp modes/registry.cpp modes/perturbation.cpp
  DEPS obms_proto obms_store_retrain obms_store obms_hal obms_hal_sim obms_hal_config obms_hal_boards obms_learn obms_common obms_asio spdlog::spdlog
       tomlplusplus::tomlplusplus PkgConfig::SYSTEMD Threads::Threads)

obms_executable(obms SOURCES main.cpp DEPS obms_daemon obms_store CLI11::CLI11)

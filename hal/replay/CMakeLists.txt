# Replay backend (obms_hal_replay): a logged session played back as a Robot.
obms_library(obms_hal_replay
  SOURCES replay_robot.cpp
  DEPS obms_hal obms_store)

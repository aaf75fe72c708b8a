# The simulated backend (obms_hal_sim): hal::SimRobot over sim::Simulation.
obms_library(obms_hal_sim
  SOURCES sim_robot.cpp
  DEPS obms_hal obms_sim)

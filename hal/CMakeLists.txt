# The HAL interface and its backends. Backends are sibling folders with the
# same shape; each adds its sources to obms_hal here.
obms_library(obms_hal
  SOURCES robot.cpp fake/fake_robot.cpp
  DEPS obms_common)

# obms_hal_config: hal::RobotDescription and sim options from TOML tables.
obms_library(obms_hal_config
  SOURCES robot_config.cpp
  DEPS obms_common obms_hal obms_hal_sim obms_sim tomlplusplus::tomlplusplus)

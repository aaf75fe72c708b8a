# I2C: the bus interface, the Linux i2c-dev bus, SRF08 / CMPS drivers and the
# simulated bus with chip models.
obms_library(obms_hal_i2c
  SOURCES bus.cpp linux_bus.cpp devices.cpp sim_bus.cpp
  DEPS obms_common)

# The simulator (obms_sim): world, geometry, differential-drive dynamics,
# MCM PID, sensor models. Pure and deterministic; no sockets, threads or
# databases (DESIGN.md).
obms_library(obms_sim
  SOURCES battery.cpp camera.cpp geometry.cpp world.cpp simulation.cpp route.cpp
  DEPS obms_common nlohmann_json::nlohmann_json)

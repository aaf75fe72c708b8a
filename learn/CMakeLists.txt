# The learn layer: RAN network, normalisation, model files. No sockets,
# threads or SQLite (DESIGN.md).
obms_library(obms_learn
  SOURCES ran.cpp kernel.cpp normalization.cpp model.cpp
  DEPS obms_common Eigen3::Eigen nlohmann_json::nlohmann_json)
# README.md specifies the floating-point evaluation order; forbid the compiler
# from fusing a*b+c into one rounding (it would change results on FMA targets).
target_compile_options(obms_learn PRIVATE -ffp-contract=off)

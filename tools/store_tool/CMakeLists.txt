# build/bin/obms-store: list, export, check, migrate and retrain from the database.
obms_executable(obms-store SOURCES main.cpp mcap_export.cpp DEPS obms_power obms_foxglove obms_ros2_msgs obms_tick_telemetry obms_store_retrain obms_store obms_learn obms_common CLI11::CLI11)

# build/bin/obms-store: list, export, check, migrate and retrain from the database.
# power_monitor.cpp: the [power] rules, to give stored battery readings their level
# in an export as live (a pure file; the rest of obms_daemon is not needed).
obms_executable(obms-store SOURCES main.cpp mcap_export.cpp ${PROJECT_SOURCE_DIR}/obms/control/power_monitor.cpp DEPS obms_foxglove obms_ros2_msgs obms_tick_telemetry obms_store_retrain obms_store obms_learn obms_common CLI11::CLI11)

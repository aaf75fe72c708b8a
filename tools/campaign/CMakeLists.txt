# The campaigns of issue 15 (docs/campaigns.md): client-side drivers
# over the real protocol (proto::Client), run against a real obms process by
# scripts/soak, scripts/deadman-campaign and scripts/crash-campaign.
obms_executable(soak-load SOURCES soak_load.cpp DEPS obms_proto CLI11::CLI11)
obms_executable(deadman-campaign SOURCES deadman_campaign.cpp
  DEPS obms_experiment obms_proto obms_test_tcp_proxy CLI11::CLI11)
obms_executable(crash-campaign SOURCES crash_campaign.cpp
  DEPS obms_experiment obms_proto obms_learn SQLite::SQLite3 CLI11::CLI11)

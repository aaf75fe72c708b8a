# The campaigns of issue 15 (docs/campaigns.md): client-side drivers
# over the real protocol (proto::Client), run against a real obms process by
# scripts/soak, scripts/deadman-campaign, scripts/crash-campaign and
# scripts/abuse (issue 27).
# What the campaigns and benchmarks share: a raw-socket protocol driver and
# /proc readers (CPU time, resident memory).
obms_library(obms_campaign_support SOURCES raw_driver.cpp proc_stats.cpp DEPS obms_proto)
obms_executable(soak-load SOURCES soak_load.cpp DEPS obms_proto CLI11::CLI11)
obms_executable(deadman-campaign SOURCES deadman_campaign.cpp
  DEPS obms_experiment obms_proto obms_campaign_support obms_test_tcp_proxy CLI11::CLI11)
obms_executable(crash-campaign SOURCES crash_campaign.cpp
  DEPS obms_experiment obms_proto obms_learn SQLite::SQLite3 CLI11::CLI11)
obms_executable(abuse-campaign SOURCES abuse_campaign.cpp
  DEPS obms_experiment obms_proto obms_campaign_support CLI11::CLI11)

# The campaigns of issue 15 (README.md, "Campaigns"): client-side drivers
# over the real protocol (proto::Client), run against a real obms process by
# scripts/soak, scripts/deadman-campaign and scripts/crash-campaign.
obms_executable(soak-load SOURCES soak_load.cpp DEPS obms_proto CLI11::CLI11)

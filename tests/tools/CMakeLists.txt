# worldgen (tools/worldgen): the generator's geometry and families in
# process, and the real binary for the command line (errors, split, bytes).
obms_test(test_worldgen
  SOURCES test_worldgen.cpp
  DEPS obms_worldgen nlohmann_json::nlohmann_json)
add_dependencies(test_worldgen worldgen)

# tools/campaign's /proc readers (CPU time, resident memory), shared by the
# campaigns and the benchmarks.
obms_test(test_proc_stats SOURCES test_proc_stats.cpp DEPS obms_campaign_support)

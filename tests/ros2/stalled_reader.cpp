// A ROS 2 subscriber that stops reading (tools/bench_obms --ros2-stalled-reader):
// reliable Cyclone DDS readers with KEEP_ALL history on obms's reliable
// topics, which never take a sample. It prints "matched" once every reader
// has matched obms's writer, then waits; the bench SIGSTOPs it, so it also
// stops acknowledging (a hung ROS 2 node). Types from ros2_types.idl.
//   stalled_reader DOMAIN
#include <dds/dds.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <vector>

#include "ros2_types.h"

int main(int argc, char** argv) {
  if (argc != 2) {
    std::fprintf(stderr, "usage: stalled_reader DOMAIN\n");
    return 2;
  }
  const int domain = std::atoi(argv[1]);
  // Loopback only, peers by unicast, as the interop tests.
  ::setenv("CYCLONEDDS_URI",
           "<CycloneDDS><Domain id=\"any\"><General><Interfaces><NetworkInterface address=\"127.0.0.1\"/></Interfaces>"
           "<AllowMulticast>false</AllowMulticast></General><Discovery><ParticipantIndex>auto</ParticipantIndex>"
           "<Peers><Peer address=\"127.0.0.1\"/></Peers></Discovery></Domain></CycloneDDS>",
           1);
  const dds_entity_t participant = dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  if (participant < 0) {
    std::fprintf(stderr, "stalled_reader: %s\n", dds_strretcode(participant));
    return 1;
  }
  struct Spec {
    const dds_topic_descriptor_t* desc;
    const char* name;
  };
  const Spec specs[] = {{&nav_msgs_msg_dds__Odometry__desc, "rt/odom"},
                        {&tf2_msgs_msg_dds__TFMessage__desc, "rt/tf"},
                        {&sensor_msgs_msg_dds__BatteryState__desc, "rt/battery_state"}};
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_SECS(10));
  dds_qset_history(qos, DDS_HISTORY_KEEP_ALL, 0);
  std::vector<dds_entity_t> readers;
  for (const Spec& s : specs) {
    const dds_entity_t topic = dds_create_topic(participant, s.desc, s.name, nullptr, nullptr);
    readers.push_back(dds_create_reader(participant, topic, qos, nullptr));
  }
  dds_delete_qos(qos);
  for (int i = 0; i < 600; ++i) {
    bool all = true;
    for (dds_entity_t r : readers) {
      dds_subscription_matched_status_t st{};
      all = all && dds_get_subscription_matched_status(r, &st) == DDS_RETCODE_OK && st.current_count > 0;
    }
    if (all) {
      std::printf("matched\n");
      std::fflush(stdout);
      for (;;) ::pause();  // never takes a sample
    }
    dds_sleepfor(DDS_MSECS(50));
  }
  std::fprintf(stderr, "stalled_reader: obms's writers not matched on domain %d in 30 s\n", domain);
  return 1;
}

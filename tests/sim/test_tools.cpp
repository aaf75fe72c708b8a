// The command-line tools, run as a user runs them: sim-probe's JSON, and
// sim-drive's run down the corridor, sonar-compare's table; bad input exits
// non-zero with a message.

#include <sys/wait.h>

#include <array>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

namespace {

const std::string kBin = std::string(OBMS_BINARY_DIR) + "/bin/";
const std::string kWorlds = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/";

struct ToolRun {
  int status = -1;
  std::string out;  // stdout and stderr together
};

ToolRun run(const std::string& cmd) {
  ToolRun r;
  FILE* p = ::popen((cmd + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  std::array<char, 4096> buf{};
  std::size_t n = 0;
  while ((n = std::fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

TEST(SimProbe, NoiseOffPrintsTheExactGeometry) {
  const ToolRun r = run(kBin + "sim-probe --world " + kWorlds + "corridor.json --pose 0.8,1.0,90 --noise off");
  ASSERT_EQ(r.status, 0) << r.out;
  const auto j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["sonar_m"].size(), 7u);
  // Centre of the 1.6 m corridor heading +y: the side sonars see the walls
  // 0.8 - 0.25 = 0.55 m away; the -60 deg sonar (axis 30 deg from +x, cone
  // 15..45 deg) meets the wall x = 1.6 along its 15 deg edge:
  // (1.6 - (0.8 + 0.25 cos 30)) / cos 15 = 0.604077.
  EXPECT_NEAR(j["sonar_m"][0].get<double>(), 0.55, 1e-9);
  EXPECT_NEAR(j["sonar_m"][1].get<double>(), (1.6 - (0.8 + 0.25 * std::cos(M_PI / 6))) / std::cos(M_PI / 12), 1e-9);
  EXPECT_EQ(j["sonar_m"][3].get<double>(), 3.0);  // nothing within 3 m ahead
  EXPECT_EQ(j["sonar_angles_deg"][0].get<double>(), -90.0);
  EXPECT_EQ(j["sonar_half_angle_deg"].get<double>(), 15.0);
  EXPECT_EQ(j["sonar_range_m"][1].get<double>(), 3.0);
  EXPECT_EQ(j["body_radius_m"].get<double>(), 0.25);
  EXPECT_EQ(j["heading_deg"].get<double>(), 90.0);
  EXPECT_EQ(j["bumpers"].get<int>(), 0);
  EXPECT_FALSE(j["collision"].get<bool>());
}

TEST(SimProbe, SameSeedSameNoisyReading) {
  const std::string base = kBin + "sim-probe --world " + kWorlds + "corridor.json --pose 0.8,1.0,90 --noise on --seed ";
  const ToolRun a = run(base + "5");
  const ToolRun b = run(base + "5");
  const ToolRun c = run(base + "6");
  ASSERT_EQ(a.status, 0) << a.out;
  EXPECT_EQ(nlohmann::json::parse(a.out)["sonar_m"], nlohmann::json::parse(b.out)["sonar_m"]);
  EXPECT_NE(nlohmann::json::parse(a.out)["sonar_m"], nlohmann::json::parse(c.out)["sonar_m"]);
}

TEST(SimProbe, CollisionAndBadInput) {
  const ToolRun hit = run(kBin + "sim-probe --world " + kWorlds + "corridor.json --pose 0.1,1.0,90");
  ASSERT_EQ(hit.status, 0) << hit.out;
  EXPECT_TRUE(nlohmann::json::parse(hit.out)["collision"].get<bool>());

  const ToolRun pose = run(kBin + "sim-probe --world " + kWorlds + "corridor.json --pose 0.8,1.0");
  EXPECT_NE(pose.status, 0);
  EXPECT_NE(pose.out.find("--pose: expected X,Y,HEADING_DEG"), std::string::npos) << pose.out;

  const std::string bad = std::string(OBMS_BINARY_DIR) + "/tests/bad_world_for_tools.json";
  std::ofstream(bad) << R"({"name": "x", "walls": [[0,0,1]], "starts": [[0,0,0]], "route": [[0,0],[1,1]], "goal": [1,1,0.3]})";
  const ToolRun w = run(kBin + "sim-probe --world " + bad + " --pose 0,0,0");
  EXPECT_NE(w.status, 0);
  EXPECT_NE(w.out.find(bad + ": walls[0]: expected 4 numbers [x1,y1,x2,y2], got 3"), std::string::npos) << w.out;
  const ToolRun d = run(kBin + "sim-drive --world " + bad + " --seconds 1");
  EXPECT_NE(d.status, 0);
  EXPECT_NE(d.out.find("walls[0]"), std::string::npos) << d.out;
}

TEST(SimDrive, DrivesTheCorridorToItsGoal) {
  const ToolRun r = run(kBin + "sim-drive --world " + kWorlds + "corridor.json --seconds 40");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("goal reached"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("collisions 0, estop never"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("s -90"), std::string::npos);  // the sonar table header
}

// sonar-compare on a small file in the real data's format: its table has
// the real column from the file (here every US1 reading at 5 m, every other
// one at 1 m), and a malformed line is refused naming the line.
TEST(SonarCompare, ReadsTheRealFormatAndNamesABadLine) {
  const std::string data = std::string(::testing::TempDir()) + "sonar_compare_data.txt";
  {
    std::ofstream f(data);
    for (int line = 0; line < 3; ++line) {
      f << "5.000";
      for (int k = 1; k < 24; ++k) f << ",1.000";
      f << ",Move-Forward\n";
    }
  }
  const ToolRun r = run(kBin + "sonar-compare --data " + data + " --seconds 20");
  ASSERT_EQ(r.status, 0) << r.out;
  EXPECT_NE(r.out.find("| US1 | 0 | 100.0 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| US2 | 15 | 0.0 |"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("| all | | 4.2 |"), std::string::npos) << r.out;
  {
    std::ofstream f(data, std::ios::app);
    f << "1.0,2.0,oops\n";
  }
  const ToolRun bad = run(kBin + "sonar-compare --data " + data + " --seconds 20");
  EXPECT_EQ(bad.status, 2);
  EXPECT_NE(bad.out.find(data + ":4: reading 3 is not a number: 'oops'"), std::string::npos) << bad.out;
}

}  // namespace

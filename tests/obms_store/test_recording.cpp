// Sessions, replay, retrain and store faults through the real TCP protocol
// (PROTOCOL.md section 11), on the lock-step simulated clock.

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <algorithm>
#include <map>
#include <numeric>

#include "store/reader.hpp"
#include "tests/obms_store/fixture.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using obms_store_test::RecordingDaemon;
using obms_test::TempDir;
using proto::Json;

std::string code_of(const common::Result<Json>& r) { return r ? std::string("ok") : r.error().code; }

// Lock-step driving: one drive + step per tick, the telemetry of every tick kept.
class Stepper {
 public:
  explicit Stepper(proto::Client& c) : c_(c) {
    auto ls = c_.request("lockstep", {{"enable", true}});
    EXPECT_TRUE(ls) << ls.error().message;
    tick_ = (*ls)["tick"].get<std::uint64_t>();
  }
  // Runs n ticks; `command(i, last telemetry)` gives the drive (none: no drive).
  template <class F>
  std::vector<proto::Telemetry> run(int n, F command) {
    std::vector<proto::Telemetry> out;
    for (int i = 0; i < n; ++i) {
      if (auto cmd = command(i, out.empty() ? nullptr : &out.back())) {
        EXPECT_TRUE(c_.drive((*cmd)[0], (*cmd)[1]));
      }
      EXPECT_TRUE(c_.step(tick_));
      auto t = c_.telemetry_after(tick_, 5s);
      EXPECT_TRUE(t) << "no telemetry after tick " << tick_;
      if (!t) break;
      tick_ = t->tick;
      out.push_back(*t);
    }
    return out;
  }
  std::vector<proto::Telemetry> idle(int n) {
    return run(n, [](int, const proto::Telemetry*) { return std::optional<std::array<double, 2>>{}; });
  }

 private:
  proto::Client& c_;
  std::uint64_t tick_ = 0;
};

// A scripted operator: neutral first, then forward steering away from the
// nearer side wall, with a slow wiggle so the network has something to learn.
std::optional<std::array<double, 2>> operator_cmd(int i, const proto::Telemetry* last) {
  if (i == 0 || last == nullptr) return std::array<double, 2>{0.0, 0.0};
  const double turn = 0.8 * (last->sonar_m.front() - last->sonar_m.back()) + 0.6 * std::sin(i / 7.0);
  return std::array<double, 2>{2.0 - turn, 2.0 + turn};
}

// set_mode, then status until the server's view shows it (obms pushes the
// loop's reply before it publishes the new snapshot, so a drive sent at once
// may still meet the old mode).
void wait_mode(proto::Client& c, const std::string& mode) {
  for (int i = 0; i < 1000; ++i) {
    auto st = c.request("status");
    ASSERT_TRUE(st);
    if ((*st)["mode"] == mode) return;
  }
  FAIL() << "status never showed mode " << mode;
}

void set_mode(proto::Client& c, const std::string& mode) {
  ASSERT_TRUE(c.set_mode(mode));
  wait_mode(c, mode);
}

std::vector<store::Sample> samples_of(const std::string& db, store::SessionId id) {
  auto reader = store::Reader::open(db);
  EXPECT_TRUE(reader) << reader.error().message;
  std::vector<store::Sample> out;
  auto cursor = reader->samples(id);
  EXPECT_TRUE(cursor);
  store::Sample s;
  while (true) {
    auto more = cursor->next(s);
    EXPECT_TRUE(more);
    if (!more || !*more) break;
    out.push_back(s);
  }
  return out;
}

Json read_json(const std::string& path) {
  std::ifstream in(path);
  EXPECT_TRUE(in) << path;
  return Json::parse(in);
}

TEST(ObmsSessions, StartStopListOverTheProtocol) {
  TempDir dir;
  RecordingDaemon d(obms_store_test::sim_config(dir));
  auto alice = d.connect(proto::Role::control, "alice");
  auto mon = d.connect(proto::Role::monitor, "watcher");

  // [store] auto_session = true (default): session 1 is open from start-up.
  auto st = alice->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["session"], 1);
  EXPECT_EQ((*st)["store"]["session"], 1);
  EXPECT_EQ((*st)["store"]["file"], d.db());
  EXPECT_EQ((*st)["store"]["writing_ok"], true);
  EXPECT_EQ((*st)["store"]["dropped"], 0);

  auto started = alice->request("session_start", {{"note", "lap one"}});
  ASSERT_TRUE(started) << started.error().message;
  EXPECT_EQ((*started)["session"], 2);
  EXPECT_EQ((*started)["ended"], 1);
  EXPECT_EQ(code_of(mon->request("session_start")), "forbidden");
  EXPECT_EQ(code_of(alice->request("session_start", {{"note", 5}})), "bad_field");

  Stepper(*alice).idle(5);
  auto list = mon->request("session_list");  // monitors may list
  ASSERT_TRUE(list) << list.error().message;
  ASSERT_EQ((*list)["sessions"].size(), 2u);
  EXPECT_EQ((*list)["current"], 2);
  const Json& s1 = (*list)["sessions"][0];
  const Json& s2 = (*list)["sessions"][1];
  EXPECT_EQ(s1["id"], 1);
  EXPECT_EQ(s1["note"], "obms started");
  EXPECT_TRUE(s1["end_utc"].is_string());
  EXPECT_EQ(s2["id"], 2);
  EXPECT_EQ(s2["operator"], "alice");  // the lease holder by default
  EXPECT_EQ(s2["note"], "lap one");
  EXPECT_TRUE(s2["end_utc"].is_null());

  auto stopped = alice->request("session_stop");
  ASSERT_TRUE(stopped);
  EXPECT_EQ((*stopped)["session"], 2);
  EXPECT_EQ(code_of(alice->request("session_stop")), "no_session");
  st = alice->request("status");
  EXPECT_TRUE((*st)["session"].is_null());
  auto t = Stepper(*alice).idle(1);
  ASSERT_EQ(t.size(), 1u);

  // Every sample of session 2 is in the file, the learner recorded for retrain.
  ASSERT_TRUE(d.store().flush().ok());
  auto reader = store::Reader::open(d.db());
  ASSERT_TRUE(reader);
  auto info = reader->session(2);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->sample_count, 5u);
  EXPECT_TRUE(info->end_t.has_value());
  EXPECT_NE(info->learner_json.find("obms-ran-model"), std::string::npos);
}

// Issue 29 over TCP: a demonstration recorded, one discarded (the network
// back to its size before it, its samples marked), episode events to a
// monitor, the rows listed to a monitor, and a monitor's estop accepted
// by default.
TEST(ObmsEpisodes, DemonstrationsDiscardEventsListAndAMonitorsEstop) {
  TempDir dir;
  RecordingDaemon d(obms_store_test::sim_config(dir));
  auto alice = d.connect(proto::Role::control, "alice");
  auto mon = d.connect(proto::Role::monitor, "watcher");
  EXPECT_EQ(code_of(mon->request("episode_start", {{"kind", "demonstration"}})), "forbidden");

  auto demo = alice->request("episode_start", {{"kind", "demonstration"}, {"note", "lap one"}});
  ASSERT_TRUE(demo) << demo.error().message;
  const std::int64_t first = (*demo)["episode"]["id"];
  auto started = mon->wait_event("episode", 5s);
  ASSERT_TRUE(started);
  EXPECT_EQ(started->body["action"], "start");
  EXPECT_EQ(started->body["kind"], "demonstration");
  wait_mode(*alice, "teleop");
  Stepper(*alice).run(60, operator_cmd);
  ASSERT_TRUE(alice->request("episode_end", {{"outcome", "success"}}));
  auto kept = alice->request("model_info");
  ASSERT_TRUE(kept);
  const auto units = (*kept)["units"].get<std::uint32_t>();
  ASSERT_GT(units, 0u);

  ASSERT_TRUE(alice->request("episode_start", {{"kind", "demonstration"}}));
  wait_mode(*alice, "teleop");
  Stepper(*alice).run(60, [](int i, const proto::Telemetry* last) -> std::optional<std::array<double, 2>> {
    if (i == 0 || last == nullptr) return std::array<double, 2>{0.0, 0.0};
    return std::array<double, 2>{3.0 * std::sin(i / 3.0), -2.0};  // nothing like the first
  });
  auto discarded = alice->request("episode_end", {{"outcome", "aborted"}, {"discard", true}});
  ASSERT_TRUE(discarded) << discarded.error().message;
  EXPECT_EQ((*discarded)["episode"]["units_end"], units);
  EXPECT_EQ((*discarded)["counts"]["discarded"], 1);
  auto after = alice->request("model_info");
  ASSERT_TRUE(after);
  EXPECT_EQ((*after)["units"], units);
  EXPECT_EQ((*after)["observations"], (*kept)["observations"]);

  auto list = mon->request("episode_list");  // monitors may list
  ASSERT_TRUE(list) << list.error().message;
  ASSERT_EQ((*list)["episodes"].size(), 2u);
  EXPECT_EQ((*list)["episodes"][0]["id"], first);
  EXPECT_EQ((*list)["episodes"][0]["note"], "lap one");
  EXPECT_EQ((*list)["episodes"][0]["operator"], "alice");
  EXPECT_EQ((*list)["episodes"][1]["discarded"], true);
  EXPECT_EQ(code_of(mon->request("episode_list", {{"session", 99}})), "no_session");

  // Samples name their episode; the discarded one's are marked through it.
  ASSERT_TRUE(d.store().flush().ok());
  const auto samples = samples_of(d.db(), 1);
  const Json& row = (*list)["episodes"][0];
  const auto start_tick = row["start_tick"].get<std::uint64_t>();
  const auto end_tick = row["end_tick"].get<std::uint64_t>();
  EXPECT_GE(end_tick - start_tick + 1, 60u);  // the 60 steps driven, and any tick before lock-step took hold
  std::size_t in_first = 0;
  for (const auto& s : samples) {
    const bool inside = s.tick >= start_tick && s.tick <= end_tick;
    EXPECT_EQ(s.episode == first, inside) << "tick " << s.tick;
    in_first += inside ? 1 : 0;
  }
  EXPECT_EQ(in_first, end_tick - start_tick + 1);

  // Anyone watching can stop the robot; clearing it needs the lease.
  auto stop = mon->request("estop");
  ASSERT_TRUE(stop) << stop.error().message;
  EXPECT_EQ((*stop)["mode"], "estop");
  EXPECT_EQ(code_of(mon->request("reset")), "forbidden");
  EXPECT_TRUE(alice->request("reset"));
}

// A robot that has run for months has thousands of sessions: the list pages
// back from the newest, and no reply is longer than the line limit (the soak
// found a single reply past 64 KiB after about 280 sessions).
TEST(ObmsSessions, ListPagesBackFromTheNewestAndEveryReplyFitsOneLine) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.server.max_line_bytes = 4096;  // a few sessions already fill a line
  RecordingDaemon d(config);
  auto alice = d.connect(proto::Role::control, "alice");
  auto mon = d.connect(proto::Role::monitor, "mon");
  const std::string note(300, 'n');
  for (int i = 0; i < 30; ++i) ASSERT_TRUE(alice->request("session_start", {{"note", note}}));  // sessions 2..31

  auto fits = [&](const Json& result) { return result.dump().size() + 512 <= config.server.max_line_bytes; };
  // No limit: the newest that fit, and the rest announced.
  auto first = mon->request("session_list");
  ASSERT_TRUE(first) << first.error().message;
  EXPECT_TRUE(fits(*first));
  EXPECT_EQ((*first)["more"], true);
  EXPECT_EQ((*first)["current"], 31);
  ASSERT_FALSE((*first)["sessions"].empty());
  EXPECT_LT((*first)["sessions"].size(), 30u);
  EXPECT_EQ((*first)["sessions"].back()["id"], 31);
  EXPECT_EQ((*first)["next_before"], (*first)["sessions"][0]["id"]);

  // Paging with a limit visits every session once, oldest first within a page.
  std::vector<std::int64_t> ids;
  Json before;
  int pages = 0;
  for (;; ++pages) {
    Json body{{"limit", 4}};
    if (!before.is_null()) body["before"] = before;
    auto page = mon->request("session_list", body);
    ASSERT_TRUE(page) << page.error().message;
    EXPECT_TRUE(fits(*page));
    const Json& list = (*page)["sessions"];
    ASSERT_LE(list.size(), 4u);
    std::vector<std::int64_t> these;
    for (const auto& s : list) these.push_back(s["id"].get<std::int64_t>());
    EXPECT_TRUE(std::is_sorted(these.begin(), these.end()));
    ids.insert(ids.begin(), these.begin(), these.end());
    if (!(*page)["more"].get<bool>()) {
      EXPECT_TRUE((*page)["next_before"].is_null());
      break;
    }
    before = (*page)["next_before"];
    ASSERT_EQ(before, list[0]["id"]);
    ASSERT_LT(pages, 40) << "paging does not end";
  }
  std::vector<std::int64_t> want(31);
  std::iota(want.begin(), want.end(), 1);
  EXPECT_EQ(ids, want);
  EXPECT_GE(pages, 7);

  auto older = mon->request("session_list", {{"before", 3}});
  ASSERT_TRUE(older);
  ASSERT_EQ((*older)["sessions"].size(), 2u);
  EXPECT_EQ((*older)["more"], false);
  EXPECT_EQ(code_of(mon->request("session_list", {{"limit", 0}})), "bad_field");
  EXPECT_EQ(code_of(mon->request("session_list", {{"limit", 1001}})), "bad_field");
  EXPECT_EQ(code_of(mon->request("session_list", {{"before", -1}})), "bad_field");
  EXPECT_EQ(code_of(mon->request("session_list", {{"limit", "5"}})), "bad_field");
}

TEST(ObmsSessions, NoDatabaseMeansNoStore) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.db.clear();
  RecordingDaemon d(config);
  auto c = d.connect(proto::Role::control, "op");
  EXPECT_EQ(code_of(c->request("session_list")), "no_store");
  EXPECT_EQ(code_of(c->request("replay", {{"session", 1}})), "no_store");
  auto st = c->request("status");
  EXPECT_TRUE((*st)["store"].is_null());
}

TEST(ObmsReplay, ReplayedTelemetryEqualsTheRecordingAndTheRobotStaysStill) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.auto_session = false;
  RecordingDaemon d(config);
  auto op = d.connect(proto::Role::control, "op");
  auto mon = d.connect(proto::Role::monitor, "mon");
  ASSERT_TRUE(op->request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  auto sid = op->request("session_start", {{"note", "replay me"}});
  ASSERT_TRUE(sid);
  const auto session = (*sid)["session"].get<std::int64_t>();
  ASSERT_TRUE(op->set_learning(true));
  set_mode(*op, "teleop");
  Stepper stepper(*op);
  const auto live = stepper.run(60, operator_cmd);
  ASSERT_EQ(live.size(), 60u);
  ASSERT_TRUE(op->set_mode("idle"));
  ASSERT_TRUE(op->request("session_stop"));
  std::map<std::uint64_t, proto::Telemetry> live_by_tick;
  for (const auto& t : live) live_by_tick[t.tick] = t;

  EXPECT_EQ(code_of(op->request("replay", {{"session", 999}, {"rate", 0}})), "no_session");
  EXPECT_EQ(code_of(mon->request("replay", {{"session", session}})), "forbidden");
  auto r = op->request("replay", {{"session", session}, {"rate", 0}});
  ASSERT_TRUE(r) << r.error().message;
  const auto n = (*r)["samples"].get<std::size_t>();
  EXPECT_EQ(n, 60u);
  wait_mode(*op, "replay");
  EXPECT_EQ(code_of(op->request("set_mode", {{"mode", "teleop"}})), "illegal_transition");

  // As fast as possible: one recorded sample per control tick.
  std::vector<proto::Telemetry> shown;
  for (int i = 0; i < 100 && (shown.empty() || shown.back().mode == "replay"); ++i) {
    auto t = stepper.idle(1);
    ASSERT_EQ(t.size(), 1u);
    if (i < 3) {
      EXPECT_EQ(code_of(op->request("drive", {{"seq", 1000 + i}, {"left", 1.0}, {"right", 1.0}})), "wrong_mode");
    }
    shown.push_back(t[0]);
  }
  ASSERT_EQ(shown.back().mode, "idle");
  shown.pop_back();
  const auto rec = samples_of(d.db(), session);
  ASSERT_EQ(shown.size(), rec.size());
  ASSERT_EQ(rec.size(), n);
  std::size_t compared_with_live = 0;
  for (std::size_t i = 0; i < rec.size(); ++i) {
    SCOPED_TRACE("sample " + std::to_string(i));
    const proto::Telemetry& t = shown[i];
    const store::Sample& s = rec[i];
    EXPECT_EQ(t.mode, "replay");
    EXPECT_EQ(t.learning, s.learning);
    ASSERT_EQ(t.sonar_m.size(), s.frame.sonar_count);
    for (std::size_t k = 0; k < t.sonar_m.size(); ++k) EXPECT_EQ(t.sonar_m[k], s.frame.sonar_range_m[k]);
    EXPECT_EQ(t.heading_deg, s.frame.compass_heading_deg);
    EXPECT_EQ(t.caster_deg, s.frame.caster_angle_deg);
    EXPECT_EQ(t.wheel_cmd_rad_s[0], s.wheel_cmd.left_rad_s);
    EXPECT_EQ(t.wheel_cmd_rad_s[1], s.wheel_cmd.right_rad_s);
    EXPECT_EQ(t.wheel_meas_rad_s[0], s.frame.wheel_speed_rad_s[0]);
    EXPECT_EQ(t.wheel_meas_rad_s[1], s.frame.wheel_speed_rad_s[1]);
    ASSERT_EQ(t.operator_cmd_rad_s.has_value(), s.operator_cmd.has_value());
    if (s.operator_cmd) {
      EXPECT_EQ((*t.operator_cmd_rad_s)[0], s.operator_cmd->left_rad_s);
      EXPECT_EQ((*t.operator_cmd_rad_s)[1], s.operator_cmd->right_rad_s);
    }
    EXPECT_EQ(t.learner_out_rad_s, s.learner_out_rad_s);
    EXPECT_EQ(t.bumpers, s.frame.bumper_bits);
    EXPECT_EQ(t.estop, s.frame.estop);
    EXPECT_EQ(t.units, s.units);
    ASSERT_TRUE(t.truth && s.frame.truth);
    EXPECT_EQ(t.truth->x_m, s.frame.truth->x_m);
    EXPECT_EQ(t.truth->y_m, s.frame.truth->y_m);
    EXPECT_EQ(t.truth->heading_deg, s.frame.truth->heading_rad * 180.0 / M_PI);
    // And what monitors saw live at that tick.
    const auto it = live_by_tick.find(s.tick);
    if (it == live_by_tick.end()) continue;
    ++compared_with_live;
    const proto::Telemetry& l = it->second;
    EXPECT_EQ(t.sonar_m, l.sonar_m);
    EXPECT_EQ(t.heading_deg, l.heading_deg);
    EXPECT_EQ(t.wheel_cmd_rad_s, l.wheel_cmd_rad_s);
    EXPECT_EQ(t.wheel_meas_rad_s, l.wheel_meas_rad_s);
    EXPECT_EQ(t.operator_cmd_rad_s, l.operator_cmd_rad_s);
    EXPECT_EQ(t.learner_out_rad_s, l.learner_out_rad_s);
    EXPECT_EQ(t.units, l.units);
    EXPECT_EQ(t.truth, l.truth);
  }
  EXPECT_EQ(compared_with_live, live.size());
  // The robot was driven while recording, then never during the replay.
  const auto& after = shown.back();
  EXPECT_GT(std::hypot(live.back().truth->x_m - live.front().truth->x_m, live.back().truth->y_m - live.front().truth->y_m), 0.1);
  auto ev = op->wait_event("replay_end", 5s);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->body["reason"], "finished");
  EXPECT_EQ(ev->body["played"], n);
  EXPECT_EQ(ev->body["session"], session);
  const auto still = stepper.idle(2);
  ASSERT_EQ(still.size(), 2u);
  EXPECT_EQ(still[1].mode, "idle");
  EXPECT_EQ(still[1].wheel_cmd_rad_s, (std::array<double, 2>{0.0, 0.0}));
  // The live pose did not move during the replay: it is where the drive ended
  // (the last recorded pose plus at most the coasting of the last tick).
  EXPECT_NEAR(still[1].truth->x_m, live.back().truth->x_m, 0.05);
  EXPECT_NEAR(still[1].truth->y_m, live.back().truth->y_m, 0.05);
  (void)after;
}

TEST(ObmsReplay, RateFollowsTheControlClockAndReplayStopEndsIt) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.auto_session = false;
  RecordingDaemon d(config);
  auto op = d.connect(proto::Role::control, "op");
  auto sid = op->request("session_start");
  ASSERT_TRUE(sid);
  Stepper stepper(*op);
  ASSERT_EQ(stepper.idle(40).size(), 40u);
  ASSERT_TRUE(op->request("session_stop"));
  auto r = op->request("replay", {{"session", (*sid)["session"]}, {"rate", 2.0}});
  ASSERT_TRUE(r) << r.error().message;
  const auto shown = stepper.idle(10);
  ASSERT_EQ(shown.size(), 10u);
  // At rate 2 every control tick advances two recorded ticks.
  EXPECT_EQ(shown[0].mode, "replay");
  auto stop = op->request("replay_stop");
  ASSERT_TRUE(stop) << stop.error().message;
  EXPECT_EQ((*stop)["played"], 19);
  auto ev = op->wait_event("replay_end", 5s);
  ASSERT_TRUE(ev);
  EXPECT_EQ(ev->body["reason"], "stopped");
  EXPECT_EQ(code_of(op->request("replay_stop")), "wrong_mode");
  EXPECT_EQ((*op->request("status"))["mode"], "idle");
}

TEST(ObmsRetrain, RetrainingARecordedSessionGivesTheOnlineNetwork) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.auto_session = false;
  // The default [learning] target = "limited": the network learns the
  // command after the speed clip and slew limit, which each sample records
  // (taught_*, schema 5) and retrain learns (issue 28).
  ASSERT_TRUE(config.learning.target_limited);
  RecordingDaemon d(config);
  auto op = d.connect(proto::Role::control, "teacher");
  ASSERT_TRUE(op->request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  auto sid = op->request("session_start");
  ASSERT_TRUE(sid);
  const auto session = (*sid)["session"].get<std::int64_t>();
  ASSERT_TRUE(op->set_learning(true));
  set_mode(*op, "teleop");
  Stepper stepper(*op);
  const auto first = stepper.run(40, operator_cmd);
  ASSERT_EQ(first.size(), 40u);
  EXPECT_GT(first.back().units, 0u);
  // A reset mid-session: retrain must replay it from the "model" event.
  ASSERT_TRUE(op->set_mode("idle"));
  ASSERT_TRUE(op->request("model_reset"));
  set_mode(*op, "teleop");
  const auto second = stepper.run(50, operator_cmd);
  ASSERT_EQ(second.size(), 50u);
  EXPECT_GT(second.back().units, 0u);
  ASSERT_TRUE(op->set_mode("idle"));
  auto online = op->request("model_save", {{"name", "online.json"}});
  ASSERT_TRUE(online) << online.error().message;
  auto online_info = op->request("model_info");
  ASSERT_TRUE(online_info);
  ASSERT_GT((*online_info)["units"].get<int>(), 0);

  // The limits mattered: some tick taught another command than was sent
  // (otherwise this test could not tell the two labels apart).
  ASSERT_TRUE(d.store().flush().ok());
  {
    auto cursor = store::Reader::open(d.db())->samples(session, /*learning_only=*/true);
    ASSERT_TRUE(cursor);
    std::size_t learned = 0;
    std::size_t limited = 0;
    ASSERT_TRUE(cursor->for_each([&](const store::Sample& s) {
      ++learned;
      ASSERT_TRUE(s.taught_cmd && s.operator_cmd) << "tick " << s.tick;
      if (s.taught_cmd->left_rad_s != s.operator_cmd->left_rad_s ||
          s.taught_cmd->right_rad_s != s.operator_cmd->right_rad_s) {
        ++limited;
      }
    }).ok());
    EXPECT_GT(learned, 0u);
    EXPECT_GT(limited, 0u);
  }

  auto re = op->request("retrain", {{"sessions", {session}}, {"name", "offline.json"}, {"load", true}}, 30s);
  ASSERT_TRUE(re) << re.error().message;
  EXPECT_EQ((*re)["units"], (*online_info)["units"]);
  EXPECT_EQ((*re)["loaded"], true);
  EXPECT_EQ((*re)["trained_on"], Json::array({session}));
  Json a = read_json((*online)["path"].get<std::string>());
  Json b = read_json((*re)["path"].get<std::string>());
  a.erase("meta");
  b.erase("meta");
  EXPECT_EQ(a, b);  // centres, widths, weights, bias, params: bit for bit
  auto loaded = op->request("model_info");
  ASSERT_TRUE(loaded);
  EXPECT_EQ((*loaded)["units"], (*online_info)["units"]);
  EXPECT_EQ((*loaded)["observations"], (*online_info)["observations"]);
  EXPECT_EQ((*loaded)["name"], "offline.json");

  // Other parameters give another network; errors are named.
  auto platt = op->request("retrain", {{"sessions", {session}}, {"preset", "platt"}, {"set", {{"eps_max", 0.4}}}}, 30s);
  ASSERT_TRUE(platt) << platt.error().message;
  EXPECT_EQ((*platt)["loaded"], false);
  EXPECT_EQ(code_of(op->request("retrain", {{"sessions", {999}}}, 30s)), "no_session");
  EXPECT_EQ(code_of(op->request("retrain", {{"sessions", Json::array()}})), "bad_field");
  EXPECT_EQ(code_of(op->request("retrain", {{"sessions", {session}}, {"preset", "magic"}})), "bad_field");
  EXPECT_EQ(code_of(op->request("retrain", {{"sessions", {session}}, {"name", "../x"}})), "bad_field");
  ASSERT_TRUE(d.store().flush().ok());
  auto models = store::Reader::open(d.db())->models();
  ASSERT_TRUE(models);
  ASSERT_GE(models->size(), 2u);
  EXPECT_EQ(models->front().trained_on, std::vector<store::SessionId>{session});
}

// [learning] compass_reference = "start": each run's reference heading is
// recorded (a run that began before the session opens it), so retraining
// measures the compass from the same headings and gives the online network.
TEST(ObmsRetrain, TheCompassFromTheStartIsRecordedSoRetrainingGivesTheOnlineNetwork) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.auto_session = false;
  // The default [learning] target = "limited": the network learns the
  // command after the speed clip and slew limit, which each sample records
  // (taught_*, schema 5) and retrain learns (issue 28).
  ASSERT_TRUE(config.learning.target_limited);
  config.learning.compass = true;
  config.learning.compass_sincos = true;
  config.learning.compass_from_start = true;
  config.learning.mirror = true;
  RecordingDaemon d(config);
  auto op = d.connect(proto::Role::control, "teacher");
  ASSERT_TRUE(op->request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  ASSERT_TRUE(op->set_learning(true));
  set_mode(*op, "teleop");
  Stepper stepper(*op);
  ASSERT_EQ(stepper.run(10, operator_cmd).size(), 10u);  // the run begins before the session
  auto sid = op->request("session_start");
  ASSERT_TRUE(sid) << sid.error().message;
  const auto session = (*sid)["session"].get<std::int64_t>();
  ASSERT_EQ(stepper.run(40, operator_cmd).size(), 40u);
  ASSERT_TRUE(op->set_mode("idle"));
  ASSERT_TRUE(op->request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 65.0}}));
  set_mode(*op, "teleop");  // a second run, from another heading
  ASSERT_EQ(stepper.run(40, operator_cmd).size(), 40u);
  ASSERT_TRUE(op->set_mode("idle"));
  auto online = op->request("model_save", {{"name", "online.json"}});
  ASSERT_TRUE(online) << online.error().message;
  auto info = op->request("model_info");
  ASSERT_TRUE(info);
  EXPECT_EQ((*info)["input_kind"], "sonar+compass");
  EXPECT_EQ((*info)["compass_reference"], "start");

  ASSERT_TRUE(d.store().flush().ok());
  auto events = store::Reader::open(d.db())->events(session);
  ASSERT_TRUE(events);
  std::vector<double> references;
  for (const auto& e : *events) {
    const Json detail = Json::parse(e.detail_json);
    if (e.kind == "model" && detail.value("action", "") == "compass_reference") {
      references.push_back(detail["heading_deg"].get<double>());
    }
  }
  ASSERT_EQ(references.size(), 2u);
  EXPECT_NEAR(references[0], 90.0, 5.0);  // compass noise on the first frame
  EXPECT_NEAR(references[1], 65.0, 5.0);

  auto re = op->request("retrain", {{"sessions", {session}}, {"name", "offline.json"}}, 30s);
  ASSERT_TRUE(re) << re.error().message;
  Json a = read_json((*online)["path"].get<std::string>());
  Json b = read_json((*re)["path"].get<std::string>());
  EXPECT_EQ(a["normalization"]["inputs"][7]["name"], "compass_from_start_deg") << a["normalization"].dump();
  a.erase("meta");
  b.erase("meta");
  EXPECT_EQ(a, b);  // measured from 0 instead, every compass input would differ by about 90 or 65 deg
}

TEST(ObmsStoreFault, AFullDatabaseStopsTheRobotAndEveryClientIsTold) {
  TempDir dir;
  auto config = obms_store_test::sim_config(dir);
  config.store.max_page_count = 40;  // ~160 KiB: full after a few hundred samples
  RecordingDaemon d(config);
  auto op = d.connect(proto::Role::control, "op");
  auto mon = d.connect(proto::Role::monitor, "mon");
  ASSERT_TRUE(op->request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  set_mode(*op, "teleop");
  Stepper stepper(*op);
  std::optional<proto::Event> fault;
  bool moved = false;
  for (int round = 0; round < 400 && !fault; ++round) {
    const auto t = stepper.run(20, [](int i, const proto::Telemetry*) {
      return std::optional<std::array<double, 2>>{i == 0 ? std::array<double, 2>{0, 0} : std::array<double, 2>{0.5, -0.5}};
    });
    for (const auto& x : t) moved = moved || x.wheel_cmd_rad_s[0] != 0.0;
    fault = mon->wait_event("store_fault", 1ms);
  }
  ASSERT_TRUE(fault) << "the capped database never filled";
  EXPECT_TRUE(moved);
  EXPECT_NE(fault->body["message"].get<std::string>().find(d.db()), std::string::npos) << fault->body.dump();
  auto ev = op->wait_event("store_fault", 5s);
  ASSERT_TRUE(ev);
  // The robot was moving: zero and idle, reason store_fault.
  auto after = stepper.idle(2);
  ASSERT_EQ(after.size(), 2u);
  EXPECT_EQ(after[1].mode, "idle");
  EXPECT_EQ(after[1].wheel_cmd_rad_s, (std::array<double, 2>{0.0, 0.0}));
  auto st = mon->request("status");
  ASSERT_TRUE(st);
  EXPECT_EQ((*st)["store"]["writing_ok"], false);
  EXPECT_TRUE((*st)["store"]["error"].is_string());
  EXPECT_GT((*st)["store"]["write_failed"].get<std::uint64_t>(), 0u);
  // The operator may re-enter teleop knowing recording is off.
  EXPECT_TRUE(op->set_mode("teleop"));
}

}  // namespace

// RequestRouter: every request goes by the request table, and every one is
// decoded into a typed form before anything acts on it (issue 26).
#include <gtest/gtest.h>

#include "obms/net/request_router.hpp"

namespace obms {
namespace {

proto::Message msg(std::string type, proto::Json body = proto::Json::object()) {
  proto::Message m;
  m.type = std::move(type);
  m.body = std::move(body);
  return m;
}

const Asker kHolder{proto::Role::control, true, "op"};
const Asker kMonitor{proto::Role::monitor, false, "watcher"};
const Asker kControlWithoutLease{proto::Role::control, false, "late"};

std::string error_code(const Routed& r) {
  const auto* e = std::get_if<RouteError>(&r);
  return e == nullptr ? std::string("(routed)") : e->code;
}

TEST(RequestRouter, DriveIsDecodedIntoATypedRequest) {
  const RequestRouter router(false, false);
  auto r = router.route(msg("drive", {{"seq", 4}, {"left", 1.5}, {"right", -2.0}, {"sent_ms", 1000.0}}), kHolder);
  const auto* io = std::get_if<IoRequest>(&r);
  ASSERT_NE(io, nullptr) << error_code(r);
  const auto* d = std::get_if<DriveRequest>(io);
  ASSERT_NE(d, nullptr);
  EXPECT_EQ(d->seq, 4u);
  EXPECT_FALSE(d->body);
  EXPECT_DOUBLE_EQ(d->left_rad_s, 1.5);
  EXPECT_DOUBLE_EQ(d->right_rad_s, -2.0);
  ASSERT_TRUE(d->sent_ms);
  EXPECT_DOUBLE_EQ(*d->sent_ms, 1000.0);

  auto v = router.route(msg("drive", {{"seq", 5}, {"linear_m_s", 0.2}, {"angular_rad_s", 0.1}}), kHolder);
  const auto* dv = std::get_if<DriveRequest>(&std::get<IoRequest>(v));
  ASSERT_NE(dv, nullptr);
  EXPECT_TRUE(dv->body);
  EXPECT_FALSE(dv->sent_ms);
}

TEST(RequestRouter, MalformedDrivesNameTheField) {
  const RequestRouter router(false, false);
  EXPECT_EQ(error_code(router.route(msg("drive", {{"left", 1.0}, {"right", 1.0}}), kHolder)), "missing_field");
  EXPECT_EQ(error_code(router.route(msg("drive", {{"seq", 1}}), kHolder)), "missing_field");
  EXPECT_EQ(error_code(router.route(msg("drive", {{"seq", 1}, {"left", 1.0}, {"right", 1.0}, {"linear_m_s", 0.1}}),
                                    kHolder)),
            "bad_field");
  EXPECT_EQ(error_code(router.route(msg("drive", {{"seq", 1}, {"left", 1e9}, {"right", 1.0}}), kHolder)), "bad_field");
  EXPECT_EQ(error_code(router.route(msg("drive", {{"seq", 1}, {"left", 1.0}, {"right", 1.0}, {"sent_ms", -5}}), kHolder)),
            "bad_field");
}

TEST(RequestRouter, AccessComesFromTheTable) {
  const RequestRouter router(true, false);
  EXPECT_EQ(error_code(router.route(msg("drive", {{"seq", 1}, {"left", 0}, {"right", 0}}), kMonitor)), "forbidden");
  EXPECT_EQ(error_code(router.route(msg("set_mode", {{"mode", "teleop"}}), kControlWithoutLease)), "forbidden");
  EXPECT_EQ(error_code(router.route(msg("estop"), kMonitor)), "forbidden");
  // Read-only requests are anyone's.
  EXPECT_TRUE(std::holds_alternative<IoRequest>(router.route(msg("status"), kMonitor)));
  EXPECT_TRUE(std::holds_alternative<Command>(router.route(msg("model_info"), kMonitor)));
  // [server] monitor_may_estop lets a monitor stop the robot.
  const RequestRouter lenient(true, true);
  EXPECT_TRUE(std::holds_alternative<Command>(lenient.route(msg("estop"), kMonitor)));
}

TEST(RequestRouter, LoopRequestsBecomeCommands) {
  const RequestRouter router(true, false);
  auto r = router.route(msg("set_mode", {{"mode", "teleop"}}), kHolder);
  const auto* c = std::get_if<Command>(&r);
  ASSERT_NE(c, nullptr) << error_code(r);
  ASSERT_TRUE(std::holds_alternative<SetModeCmd>(*c));
  EXPECT_EQ(std::get<SetModeCmd>(*c).mode, "teleop");
  // session_start's operator defaults to the asker's hello name.
  auto s = router.route(msg("session_start"), kHolder);
  EXPECT_EQ(std::get<SessionStartCmd>(std::get<Command>(s)).operator_name, "op");
}

TEST(RequestRouter, SimulatorRequestsNeedASimulator) {
  const RequestRouter real(false, false);
  EXPECT_EQ(error_code(real.route(msg("sim_place", {{"x", 0}, {"y", 0}, {"heading_deg", 0}}), kHolder)),
            "not_simulated");
  const RequestRouter sim(true, false);
  EXPECT_TRUE(std::holds_alternative<Command>(sim.route(msg("sim_place", {{"x", 0}, {"y", 0}, {"heading_deg", 0}}), kHolder)));
}

TEST(RequestRouter, UnknownAndHandshakeTypes) {
  const RequestRouter router(false, false);
  EXPECT_EQ(error_code(router.route(msg("fly"), kHolder)), "unknown_type");
  EXPECT_EQ(error_code(router.route(msg("hello"), kHolder)), "bad_message");
  EXPECT_EQ(error_code(router.route(msg("auth"), kHolder)), "bad_message");
}

TEST(RequestRouter, StepAndSubscribeAreTyped) {
  const RequestRouter router(false, false);
  auto st = router.route(msg("step", {{"tick", 12}}), kHolder);
  EXPECT_EQ(std::get<StepRequest>(std::get<IoRequest>(st)).tick, 12u);
  EXPECT_EQ(error_code(router.route(msg("step"), kHolder)), "missing_field");
  auto sub = router.route(msg("subscribe", {{"rate_hz", 5.0}}), kMonitor);
  EXPECT_DOUBLE_EQ(std::get<SubscribeRequest>(std::get<IoRequest>(sub)).rate_hz, 5.0);
  EXPECT_EQ(error_code(router.route(msg("subscribe", {{"rate_hz", -1.0}}), kMonitor)), "bad_field");
}

TEST(RequestRouter, WhichRequestsTheIoThreadAnswers) {
  for (const char* t : {"ping", "status", "subscribe", "drive", "release", "step"}) {
    EXPECT_TRUE(RequestRouter::answered_on_io(t)) << t;
  }
  for (const char* t : {"set_mode", "model_info", "model_save", "sim_place", "estop", "lockstep"}) {
    EXPECT_FALSE(RequestRouter::answered_on_io(t)) << t;
  }
}

}  // namespace
}  // namespace obms

// Typed server -> client messages: each one round-trips (typed -> JSON line
// -> typed), decodes the literal line PROTOCOL.md shows (or the line obms
// builds today, where the spec shows none), and names the field when the
// input is bad.

#include <gtest/gtest.h>

#include <ostream>
#include <string>

#include "proto/messages.hpp"

namespace {

using proto::Json;

// Encodes as a line and decodes it again, as the two ends of a connection do.
Json over_the_wire(const Json& j) {
  const auto line = proto::encode(j);
  EXPECT_EQ(line.back(), '\n');
  auto m = proto::decode(std::string_view(line).substr(0, line.size() - 1));
  EXPECT_TRUE(m) << line;
  return m ? m->body : Json();
}

// The error names `field` (as "<message>.<field>") and has `code`.
template <class T>
void expect_error(const common::Result<T>& r, std::string_view code, std::string_view field) {
  ASSERT_FALSE(r) << "decoded although " << field << " is bad";
  EXPECT_EQ(r.error().code, code) << r.error().message;
  EXPECT_NE(r.error().message.find(field), std::string::npos) << r.error().message;
}

// ---------------------------------------------------------------------------
// Telemetry

proto::Telemetry sample() {
  proto::Telemetry t;
  t.t_s = 12.35;
  t.tick = 247;
  t.mode = "teleop";
  t.learning = true;
  t.sonar_m = {3.0, 2.1, 1.4};
  t.heading_deg = -12.5;
  t.caster_deg = 1.0;
  t.wheel_cmd_rad_s = {2.0, 2.4};
  t.wheel_meas_rad_s = {1.98, 2.37};
  t.operator_cmd_rad_s = std::array<double, 2>{2.0, 2.4};
  t.learner_out_rad_s = std::array<double, 2>{1.9, 2.5};
  t.perturb_rad_s = std::array<double, 2>{-0.3, 0.3};
  t.bumpers = 5;
  t.intervention = true;
  t.seq = 1042;
  t.units = 35;
  t.operator_info = proto::OperatorInfo{3, "rcss"};
  t.lockstep = true;
  t.pose = proto::PlanarPose{1.18, -0.36, -12.4};
  t.truth = proto::PlanarPose{1.2, -0.35, -12.0};
  t.dropped = 2;
  return t;
}

proto::Telemetry replaying() {
  auto t = sample();
  t.mode = "replay";
  t.has_store = true;
  t.session_id = 9;
  t.replay = proto::ReplayInfo{4, 1203, 60.15, "teleop", 0.0, 1203, 2400};
  return t;
}

TEST(Telemetry, RoundTripsThroughTheWireFormat) {
  const auto t = sample();
  auto back = proto::telemetry_from_json(over_the_wire(proto::to_json(t)));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
}

TEST(Telemetry, SessionAndReplayRoundTrip) {
  const auto t = replaying();
  const Json j = proto::to_json(t);
  EXPECT_EQ(j["session"], 9);
  EXPECT_EQ(j["replay"]["mode"], "teleop");
  auto back = proto::telemetry_from_json(over_the_wire(j));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
}

// Issue 29: the open episode rides on telemetry, absent when none is open.
TEST(Telemetry, EpisodeRoundTripsAndIsAbsentWhenNoneIsOpen) {
  auto t = sample();
  EXPECT_FALSE(proto::to_json(t).contains("episode"));
  t.episode = proto::EpisodeInfo{5, "correction", 4, 5301};
  const Json j = proto::to_json(t);
  EXPECT_EQ(j["episode"]["kind"], "correction");
  EXPECT_EQ(j["episode"]["parent"], 4);
  auto back = proto::telemetry_from_json(over_the_wire(j));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
}

TEST(Telemetry, SessionIsAbsentWithoutDatabaseAndNullWithoutOpenSession) {
  auto t = sample();
  EXPECT_FALSE(proto::to_json(t).contains("session"));  // no database
  t.has_store = true;
  const Json null_session = proto::to_json(t);
  ASSERT_TRUE(null_session.contains("session"));
  EXPECT_TRUE(null_session["session"].is_null());
  auto back = proto::telemetry_from_json(null_session);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(back->has_store);
  EXPECT_FALSE(back->session_id);
  EXPECT_EQ(*back, t);
}

TEST(Telemetry, NullsAndAbsentTruthDecode) {
  auto t = sample();
  t.operator_info.reset();
  t.truth.reset();
  t.pose.reset();
  t.seq.reset();
  t.operator_cmd_rad_s.reset();
  t.learner_out_rad_s.reset();
  t.perturb_rad_s.reset();
  t.fault = "motor board silent";
  const auto j = proto::to_json(t);
  EXPECT_TRUE(j["operator"].is_null());
  EXPECT_TRUE(j["perturb_rad_s"].is_null());
  EXPECT_FALSE(j.contains("truth"));
  EXPECT_FALSE(j.contains("pose"));
  EXPECT_FALSE(j.contains("replay"));
  auto back = proto::telemetry_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
}

// PROTOCOL.md section 8, the example line (joined).
constexpr const char* kDocTelemetry =
    R"({"type":"telemetry","t":12.35,"tick":247,"mode":"teleop","learning":true,)"
    R"("sonar_m":[3.0,2.1,1.4,1.2,1.5,2.2,3.0],"heading_deg":-12.5,"caster_deg":1.0,)"
    R"("wheel_cmd_rad_s":[2.0,2.4],"wheel_meas_rad_s":[1.98,2.37],)"
    R"("operator_cmd_rad_s":[2.0,2.4],"learner_out_rad_s":[1.9,2.5],"perturb_rad_s":null,)"
    R"("bumpers":0,"estop":false,"fault":null,"deadman":false,"neutral_required":false,)"
    R"("intervention":false,"seq":1042,"units":35,)"
    R"("operator":{"client_id":3,"name":"rcss@laptop"},"lockstep":false,)"
    R"("pose":{"x":1.18,"y":-0.36,"heading_deg":-12.4},"truth":{"x":1.20,"y":-0.35,"heading_deg":-12.0},"dropped":0})";

TEST(Telemetry, DecodesTheProtocolExample) {
  auto t = proto::telemetry_from_json(Json::parse(kDocTelemetry));
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_DOUBLE_EQ(t->t_s, 12.35);
  EXPECT_EQ(t->tick, 247u);
  EXPECT_EQ(t->sonar_m.size(), 7u);
  EXPECT_EQ(t->wheel_meas_rad_s, (std::array<double, 2>{1.98, 2.37}));
  ASSERT_TRUE(t->learner_out_rad_s);
  EXPECT_EQ(*t->learner_out_rad_s, (std::array<double, 2>{1.9, 2.5}));
  EXPECT_FALSE(t->perturb_rad_s);
  EXPECT_FALSE(t->fault);
  EXPECT_EQ(t->seq, std::optional<std::uint64_t>(1042));
  ASSERT_TRUE(t->operator_info);
  EXPECT_EQ(t->operator_info->name, "rcss@laptop");
  ASSERT_TRUE(t->truth);
  EXPECT_DOUBLE_EQ(t->truth->x_m, 1.20);
  ASSERT_TRUE(t->pose);
  EXPECT_DOUBLE_EQ(t->pose->heading_deg, -12.4);
  EXPECT_FALSE(t->has_store);
  EXPECT_FALSE(t->replay);
  // Nothing in the line is lost: encoding the decoded message gives it back.
  EXPECT_EQ(proto::to_json(*t), Json::parse(kDocTelemetry));
}

TEST(Telemetry, DecodesTheReplayObjectOfSection11) {
  // The section 8 example as a replay shows it: section 11.2's replay object
  // and section 11.3's session field added.
  Json j = Json::parse(kDocTelemetry);
  j["mode"] = "replay";
  j["session"] = 9;
  j["replay"] = Json::parse(R"({"session":4,"tick":1203,"t":60.15,"mode":"teleop","rate":0,"played":1203,"samples":2400})");
  auto t = proto::telemetry_from_json(j);
  ASSERT_TRUE(t) << t.error().message;
  EXPECT_TRUE(t->has_store);
  EXPECT_EQ(t->session_id, std::optional<std::uint64_t>(9));
  ASSERT_TRUE(t->replay);
  EXPECT_EQ(*t->replay, (proto::ReplayInfo{4, 1203, 60.15, "teleop", 0.0, 1203, 2400}));
  EXPECT_EQ(proto::to_json(*t), j);
}

TEST(Telemetry, MissingFieldIsNamed) {
  auto j = proto::to_json(sample());
  j.erase("wheel_cmd_rad_s");
  expect_error(proto::telemetry_from_json(j), "missing_field", "telemetry.wheel_cmd_rad_s");
}

TEST(Telemetry, WrongTypesAreNamed) {
  auto j = proto::to_json(replaying());
  j["bumpers"] = "none";
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.bumpers");
  j = proto::to_json(replaying());
  j["sonar_m"] = Json::array({1.0, "far"});
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.sonar_m");
  j = proto::to_json(replaying());
  j["session"] = "nine";
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.session");
  j = proto::to_json(replaying());
  j["replay"] = 4;
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.replay");
  j = proto::to_json(replaying());
  j["operator"] = Json{{"client_id", -1}, {"name", "x"}};
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.operator.client_id");
}

TEST(Telemetry, ReplayObjectFieldsAreRequiredAndNamed) {
  for (const char* key : {"session", "tick", "t", "mode", "rate", "played", "samples"}) {
    auto j = proto::to_json(replaying());
    j["replay"].erase(key);
    expect_error(proto::telemetry_from_json(j), "missing_field", std::string("telemetry.replay.") + key);
  }
}

TEST(Telemetry, AnotherMessageIsNotTakenForTelemetry) {
  auto j = proto::to_json(sample());
  j["type"] = "welcome";
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.type");
}

// ---------------------------------------------------------------------------
// Welcome

// PROTOCOL.md section 3, the example line (joined).
constexpr const char* kDocWelcome =
    R"({"type":"welcome","version":1,"server":"obms/0.1.0","client_id":3,"role":"control",)"
    R"("lease":true,"control_rate_hz":20.0,"clock":"lockstep","hal":"sim","simulated":true,)"
    R"("world":"corridor","deadman_s":0.5,"max_line_bytes":65536,)"
    R"("modes":["idle","teleop","autonomous","estop","fault"],"drive_modes":["teleop","autonomous"],)"
    R"("robot":{"sonar_count":7,"sonar_angles_deg":[-90,-60,-30,0,30,60,90],)"
    R"("sonar_min_m":[0.1,0.1,0.1,0.1,0.1,0.1,0.1],"sonar_max_m":[3.0,3.0,3.0,3.0,3.0,3.0,3.0],)"
    R"("has_compass":true,"wheel_radius_m":0.08,"wheel_base_m":0.4,"max_wheel_speed_rad_s":8.0},)"
    R"("limits":{"max_wheel_speed_rad_s":6.0,"max_wheel_accel_rad_s2":12.0}})";

proto::Welcome welcome_sample() {
  proto::Welcome w;
  w.version = 1;
  w.server = "obms/0.1.0";
  w.client_id = 3;
  w.role = proto::Role::control;
  w.lease = true;
  w.control_rate_hz = 20.0;
  w.clock = "lockstep";
  w.hal = "sim";
  w.simulated = true;
  w.world = "corridor";
  w.deadman_s = 0.5;
  w.max_line_bytes = 65536;
  w.modes = {"idle", "teleop", "autonomous", "estop", "fault"};
  w.drive_modes = std::vector<std::string>{"teleop", "autonomous"};
  w.sonar_count = 7;
  w.sonar_angles_deg = {-90, -60, -30, 0, 30, 60, 90};
  w.sonar_min_m = std::vector<double>(7, 0.1);
  w.sonar_max_m = std::vector<double>(7, 3.0);
  w.has_compass = true;
  w.wheel_radius_m = 0.08;
  w.wheel_base_m = 0.4;
  w.robot_max_wheel_speed_rad_s = 8.0;
  w.max_wheel_speed_rad_s = 6.0;
  w.max_wheel_accel_rad_s2 = 12.0;
  return w;
}

TEST(Welcome, DecodesTheProtocolExample) {
  const Json j = Json::parse(kDocWelcome);
  auto w = proto::welcome_from_json(j);
  ASSERT_TRUE(w) << w.error().message;
  auto expected = welcome_sample();
  expected.raw = j;  // the decoder keeps the message as received
  EXPECT_EQ(*w, expected);
  EXPECT_EQ(proto::to_json(*w), j);
}

TEST(Welcome, RoundTripsThroughTheWireFormat) {
  auto w = welcome_sample();
  w.world.reset();
  w.role = proto::Role::monitor;
  w.lease = false;
  const Json j = over_the_wire(proto::to_json(w));
  EXPECT_TRUE(j["world"].is_null());
  auto back = proto::welcome_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  w.raw = j;
  EXPECT_EQ(*back, w);
}

TEST(Welcome, WorldStartsRoundTripAndBadOnesAreNamed) {
  auto w = welcome_sample();
  EXPECT_FALSE(proto::to_json(w).contains("world_starts"));  // none: the field is left out
  w.world_starts = {{0.8, 0.6, 90.0}, {1.0, 2.0, -45.0}};
  const Json j = over_the_wire(proto::to_json(w));
  ASSERT_TRUE(j.contains("world_starts"));
  EXPECT_EQ(j["world_starts"], Json::parse("[[0.8,0.6,90.0],[1.0,2.0,-45.0]]"));
  auto back = proto::welcome_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(back->world_starts, w.world_starts);
  Json bad = j;
  bad["world_starts"][1] = Json::parse("[1, \"x\", 0]");
  expect_error(proto::welcome_from_json(bad), "bad_field", "welcome.world_starts[1]");
  bad["world_starts"] = 3;
  expect_error(proto::welcome_from_json(bad), "bad_field", "welcome.world_starts");
}

TEST(Welcome, DriveModesAreOptional) {
  auto w = welcome_sample();
  w.drive_modes.reset();
  const Json j = proto::to_json(w);
  EXPECT_FALSE(j.contains("drive_modes"));  // what obms sends today
  auto back = proto::welcome_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_FALSE(back->drive_modes);
}

TEST(Welcome, MissingFieldsAreNamed) {
  auto j = Json::parse(kDocWelcome);
  j.erase("max_line_bytes");
  expect_error(proto::welcome_from_json(j), "missing_field", "welcome.max_line_bytes");
  j = Json::parse(kDocWelcome);
  j["robot"].erase("wheel_base_m");
  expect_error(proto::welcome_from_json(j), "missing_field", "welcome.robot.wheel_base_m");
  j = Json::parse(kDocWelcome);
  j["limits"].erase("max_wheel_accel_rad_s2");
  expect_error(proto::welcome_from_json(j), "missing_field", "welcome.limits.max_wheel_accel_rad_s2");
  j = Json::parse(kDocWelcome);
  j.erase("robot");
  expect_error(proto::welcome_from_json(j), "missing_field", "welcome.robot");
}

TEST(Welcome, WrongTypesAreNamed) {
  auto j = Json::parse(kDocWelcome);
  j["lease"] = 1;
  expect_error(proto::welcome_from_json(j), "bad_field", "welcome.lease");
  j = Json::parse(kDocWelcome);
  j["role"] = "admin";
  expect_error(proto::welcome_from_json(j), "bad_field", "welcome.role");
  j = Json::parse(kDocWelcome);
  j["drive_modes"] = Json::array({"teleop", 3});
  expect_error(proto::welcome_from_json(j), "bad_field", "welcome.drive_modes");
  j = Json::parse(kDocWelcome);
  j["world"] = 5;
  expect_error(proto::welcome_from_json(j), "bad_field", "welcome.world");
}

TEST(Welcome, SonarArraysMustHaveOneValuePerSonar) {
  auto j = Json::parse(kDocWelcome);
  j["robot"]["sonar_min_m"] = Json::array({0.1, 0.1});
  expect_error(proto::welcome_from_json(j), "bad_field", "welcome.robot.sonar_min_m");
}

// ---------------------------------------------------------------------------
// Challenge, replies and errors

TEST(Challenge, DecodesTheProtocolExampleAndRoundTrips) {
  constexpr const char* line =
      R"({"type":"challenge","nonce":"5f1c0a9e3b7d4c2a8e6f1b0d9c3a7e5f2b4d6c8a0e1f3b5d7c9a2e4f6b8d0c1a"})";
  auto c = proto::challenge_from_json(Json::parse(line));
  ASSERT_TRUE(c) << c.error().message;
  EXPECT_EQ(c->nonce, "5f1c0a9e3b7d4c2a8e6f1b0d9c3a7e5f2b4d6c8a0e1f3b5d7c9a2e4f6b8d0c1a");
  EXPECT_EQ(proto::to_json(*c), Json::parse(line));
  auto back = proto::challenge_from_json(over_the_wire(proto::to_json(*c)));
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, *c);
}

TEST(Challenge, BadNonceIsNamed) {
  expect_error(proto::challenge_from_json(Json::parse(R"({"type":"challenge"})")), "missing_field", "challenge.nonce");
  expect_error(proto::challenge_from_json(Json::parse(R"({"type":"challenge","nonce":"ABC"})")), "bad_field",
               "challenge.nonce");
}

TEST(Reply, DecodesTheProtocolExampleAndRoundTrips) {
  constexpr const char* line = R"({"type":"reply","id":1,"result":{"x":0.5,"y":0.0,"heading_deg":0.0}})";
  auto r = proto::reply_from_json(Json::parse(line));
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->id, 1u);
  EXPECT_EQ(r->result["x"], 0.5);
  EXPECT_EQ(proto::to_json(*r), Json::parse(line));
  auto back = proto::reply_from_json(over_the_wire(proto::to_json(*r)));
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, *r);
}

TEST(Reply, BadFieldsAreNamed) {
  expect_error(proto::reply_from_json(Json::parse(R"({"type":"reply","result":{}})")), "missing_field", "reply.id");
  expect_error(proto::reply_from_json(Json::parse(R"({"type":"reply","id":2,"result":[1]})")), "bad_field",
               "reply.result");
}

TEST(ErrorReply, DecodesTheProtocolExamples) {
  constexpr const char* forbidden =
      R"({"type":"error","id":12,"error":{"code":"forbidden","message":"monitors are read-only"}})";
  auto e = proto::error_reply_from_json(Json::parse(forbidden));
  ASSERT_TRUE(e) << e.error().message;
  EXPECT_EQ(*e, (proto::ErrorReply{12, proto::ErrorCode::forbidden, "monitors are read-only"}));
  EXPECT_EQ(proto::to_json(*e), Json::parse(forbidden));

  constexpr const char* bad_mode =
      R"json({"type":"error","id":5,"error":{"code":"bad_field","message":"set_mode.mode: unknown mode 'warp' (known: idle, teleop, autonomous, estop, fault)"}})json";
  auto m = proto::error_reply_from_json(Json::parse(bad_mode));
  ASSERT_TRUE(m) << m.error().message;
  EXPECT_EQ(m->code, proto::ErrorCode::bad_field);
}

TEST(ErrorReply, RoundTripsWithAndWithoutId) {
  for (const auto& e : {proto::ErrorReply{std::nullopt, proto::ErrorCode::line_too_long, "line too long"},
                        proto::ErrorReply{7, proto::ErrorCode::no_store, ""}}) {
    const Json j = over_the_wire(proto::to_json(e));
    EXPECT_TRUE(j.contains("id"));  // null, not absent, when there is none
    auto back = proto::error_reply_from_json(j);
    ASSERT_TRUE(back) << back.error().message;
    EXPECT_EQ(*back, e);
  }
}

TEST(ErrorReply, BadFieldsAreNamed) {
  expect_error(proto::error_reply_from_json(Json::parse(R"({"type":"error","id":1,"error":{"code":"warp_core","message":"m"}})")),
               "bad_field", "error.error.code");
  expect_error(proto::error_reply_from_json(Json::parse(R"({"type":"error","id":1,"error":{"code":"busy"}})")),
               "missing_field", "error.error.message");
  expect_error(proto::error_reply_from_json(Json::parse(R"({"type":"error","id":1})")), "missing_field",
               "error.error");
  expect_error(proto::error_reply_from_json(Json::parse(R"({"type":"error","id":"x","error":{"code":"busy","message":""}})")),
               "bad_field", "error.id");
}

// ---------------------------------------------------------------------------
// Events: one case per event, with the line obms sends (from PROTOCOL.md where
// it shows one, else as obms/server.cpp and obms/recording.cpp build it).

struct EventCase {
  std::string label;
  proto::ServerEvent event;
  const char* line;
};

// gtest names the case by its label instead of dumping its bytes.
void PrintTo(const EventCase& c, std::ostream* os) { *os << c.label; }

class EventRoundTrip : public testing::TestWithParam<EventCase> {};

TEST_P(EventRoundTrip, EncodesToTheServersLineAndDecodesBack) {
  const auto& c = GetParam();
  const Json wire = Json::parse(c.line);
  EXPECT_EQ(proto::to_json(c.event), wire);
  EXPECT_EQ(proto::event_name(c.event), wire["event"].get<std::string>());
  auto decoded = proto::event_from_json(wire);
  ASSERT_TRUE(decoded) << decoded.error().message;
  EXPECT_EQ(*decoded, c.event);
  auto back = proto::event_from_json(over_the_wire(proto::to_json(c.event)));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, c.event);
}

INSTANTIATE_TEST_SUITE_P(
    EveryEvent, EventRoundTrip,
    testing::Values(
        // PROTOCOL.md section 12
        EventCase{"mode", proto::ModeEvent{"teleop", "idle", "request"},
                  R"({"type":"event","event":"mode","mode":"teleop","previous":"idle","reason":"request"})"},
        EventCase{"lease", proto::LeaseEvent{proto::OperatorInfo{1, "runner"}, "granted"},
                  R"({"type":"event","event":"lease","operator":{"client_id":1,"name":"runner"},"reason":"granted"})"},
        EventCase{"lease_released", proto::LeaseEvent{std::nullopt, "released"},
                  R"({"type":"event","event":"lease","operator":null,"reason":"released"})"},
        // PROTOCOL.md section 4
        EventCase{"lease_lost", proto::LeaseLostEvent{"taken_over", proto::OperatorInfo{5, "..."}},
                  R"({"type":"event","event":"lease_lost","reason":"taken_over","by":{"client_id":5,"name":"..."}})"},
        EventCase{"fault", proto::FaultEvent{"motor board: no answer"},
                  R"({"type":"event","event":"fault","message":"motor board: no answer"})"},
        EventCase{"deadman", proto::DeadmanEvent{6.5}, R"({"type":"event","event":"deadman","t":6.5})"},
        EventCase{"shutdown", proto::ShutdownEvent{"SIGTERM"},
                  R"({"type":"event","event":"shutdown","reason":"SIGTERM"})"},
        // PROTOCOL.md section 11.2
        EventCase{"replay_end", proto::ReplayEndEvent{4, 2400, "finished"},
                  R"({"type":"event","event":"replay_end","session":4,"played":2400,"reason":"finished"})"},
        // PROTOCOL.md section 11.3
        EventCase{"store_fault", proto::StoreFaultEvent{"/var/lib/obms/obms.db: database or disk is full"},
                  R"({"type":"event","event":"store_fault","message":"/var/lib/obms/obms.db: database or disk is full"})"},
        EventCase{"store_ok", proto::StoreOkEvent{}, R"({"type":"event","event":"store_ok"})"},
        // PROTOCOL.md section 9 (its example)
        EventCase{"camera_recording", proto::CameraRecordingEvent{"stopped", "budget", 268435000, 268435456},
                  R"({"type":"event","event":"camera_recording","state":"stopped","reason":"budget",)"
                  R"("recorded_bytes":268435000,"budget_bytes":268435456})"},
        // PROTOCOL.md section 7.2 (its example)
        EventCase{"episode_start", proto::EpisodeEvent{"start", 5, "correction", 4, 5301, std::nullopt, std::nullopt, "", false, 38},
                  R"({"type":"event","event":"episode","action":"start","id":5,"kind":"correction","parent":4,"start_tick":5301,)"
                  R"("end_tick":null,"outcome":null,"reason":"","discarded":false,"units":38})"},
        EventCase{"episode_end", proto::EpisodeEvent{"end", 4, "trial", std::nullopt, 5120, 5300, "failure", "takeover", false, 38},
                  R"({"type":"event","event":"episode","action":"end","id":4,"kind":"trial","parent":null,"start_tick":5120,)"
                  R"("end_tick":5300,"outcome":"failure","reason":"takeover","discarded":false,"units":38})"}),
    [](const testing::TestParamInfo<EventCase>& p) { return p.param.label; });

TEST(Event, MissingFieldsAreNamed) {
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"mode","mode":"idle","reason":"reset"})")),
               "missing_field", "mode.previous");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"lease","reason":"granted"})")),
               "missing_field", "lease.operator");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"replay_end","session":4,"reason":"stopped"})")),
               "missing_field", "replay_end.played");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"deadman"})")), "missing_field",
               "deadman.t");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event"})")), "missing_field", "event.event");
}

TEST(Event, WrongTypesAreNamed) {
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"replay_end","session":4,"played":"all","reason":"finished"})")),
               "bad_field", "replay_end.played");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"lease_lost","reason":"taken_over","by":5})")),
               "bad_field", "lease_lost.by");
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"fault","message":false})")),
               "bad_field", "fault.message");
}

TEST(Event, UnknownEventIsUnknownTypeSoClientsCanSkipIt) {
  expect_error(proto::event_from_json(Json::parse(R"({"type":"event","event":"warp"})")), "unknown_type", "warp");
}

}  // namespace

// Issue 30: the battery object (PROTOCOL.md section 8, "Battery") and event (section 9).
TEST(Battery, TelemetryCarriesTheBatteryObjectWithNullsForMissingValues) {
  auto t = sample();
  proto::BatteryInfo b;
  b.level = "fault";
  b.voltage_v = 25.93;
  b.reason = "battery data missing (voltage ok, current none, charge none)";
  t.battery = b;
  const Json j = proto::to_json(t);
  ASSERT_TRUE(j.contains("battery"));
  EXPECT_EQ(j["battery"]["level"], "fault");
  EXPECT_TRUE(j["battery"]["current_a"].is_null());  // missing is null on the wire, never 0
  EXPECT_TRUE(j["battery"]["charge"].is_null());
  auto back = proto::telemetry_from_json(over_the_wire(j));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, t);
  EXPECT_FALSE(proto::to_json(sample()).contains("battery"));  // no battery sensor: absent
}

TEST(Battery, TheProtocolExampleDecodesAndBadFieldsAreNamed) {
  Json j = proto::to_json(sample());
  j["battery"] = Json::parse(R"({"level":"warning","voltage_v":25.93,"current_a":1.71,"charge":0.241,
      "temperature_c":25.4,"average_current_a":1.68,"remaining_s":560.0,
      "reason":"battery charge 24 % below the warning level 25 %"})");
  auto back = proto::telemetry_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_TRUE(back->battery);
  EXPECT_EQ(back->battery->level, "warning");
  EXPECT_EQ(*back->battery->remaining_s, 560.0);
  j["battery"]["charge"] = "low";
  expect_error(proto::telemetry_from_json(j), "bad_field", "telemetry.battery.charge");
  j["battery"].erase("charge");
  j["battery"].erase("level");
  expect_error(proto::telemetry_from_json(j), "missing_field", "telemetry.battery.level");
}

TEST(Battery, TheEventRoundTrips) {
  proto::BatteryEvent e;
  e.battery.level = "critical";
  e.battery.charge = 0.099;
  e.battery.voltage_v = 25.3;
  e.previous = "warning";
  const Json j = proto::to_json(proto::ServerEvent{e});
  EXPECT_EQ(j["event"], "battery");
  EXPECT_EQ(j["level"], "critical");
  EXPECT_EQ(j["previous"], "warning");
  auto back = proto::event_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  ASSERT_TRUE(std::holds_alternative<proto::BatteryEvent>(*back));
  EXPECT_EQ(std::get<proto::BatteryEvent>(*back), e);
}

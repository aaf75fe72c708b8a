// The typed answers of the control thread (obms/control/replies.hpp) and
// their one encoder (obms/net/reply_encoder.hpp): the wire form of each
// result, the error line, what is not sent, and how lower layers' error
// codes become protocol codes (issue 26).

#include <gtest/gtest.h>

#include "obms/net/reply_encoder.hpp"
#include "store/sqlite.hpp"

namespace obms {
namespace {

using proto::ErrorCode;
using proto::Json;

ReplyContext context(std::size_t max_line_bytes = 65536) {
  return ReplyContext{"teach", Json{{"kind", "none"}}, max_line_bytes};
}

Json line_of(Answer a, std::optional<std::uint64_t> id = 7) {
  auto line = encode_reply(LoopReply{3, id, std::move(a)}, context());
  EXPECT_TRUE(line.has_value());
  return line.value_or(Json());
}

store::SessionInfo session(std::int64_t id, std::size_t note_bytes = 0) {
  store::SessionInfo s;
  s.id = id;
  s.start_utc = "2026-12-25T00:00:00Z";
  s.operator_name = "ana";
  s.note = std::string(note_bytes, 'n');
  return s;
}

TEST(ReplyEncoder, AResultIsAReplyWithItsIdAndTheProtocolsFieldNames) {
  const Json j = line_of(ModeResult{"teleop", "idle"});
  EXPECT_EQ(j["type"], "reply");
  EXPECT_EQ(j["id"], 7);
  EXPECT_EQ(j["result"], (Json{{"mode", "teleop"}, {"previous", "idle"}}));
  // estop and reset name no previous mode.
  EXPECT_FALSE(line_of(ModeResult{"estop", std::nullopt})["result"].contains("previous"));
  EXPECT_EQ(line_of(PoseResult{1.5, -2.0, 90.0})["result"], (Json{{"x", 1.5}, {"y", -2.0}, {"heading_deg", 90.0}}));
  EXPECT_EQ(line_of(SessionStartedResult{4, std::nullopt})["result"], (Json{{"session", 4}, {"ended", nullptr}}));
  EXPECT_EQ(line_of(SessionStartedResult{5, 4})["result"]["ended"], 4);
}

TEST(ReplyEncoder, TheModelObjectIsTheSameForModelRequestsAndStatus) {
  ModelSummary m;
  m.units = 12;
  m.inputs = 7;
  m.input_kind = "sonar";
  const Json reply = line_of(ModelResult{m})["result"];
  EXPECT_EQ(reply, model_json(m, context()));
  EXPECT_EQ(reply["preset"], "teach");
  EXPECT_EQ(reply["outputs"], 2);
  EXPECT_EQ(reply["name"], nullptr);  // never saved or loaded
  m.name = "corridor.json";
  EXPECT_EQ(model_json(m, context())["name"], "corridor.json");
}

TEST(ReplyEncoder, AnErrorIsAnErrorLineWithTheTypedCodesWireString) {
  const Json j = line_of(ReplyError{ErrorCode::wrong_mode, "set idle first"});
  EXPECT_EQ(j["type"], "error");
  EXPECT_EQ(j["id"], 7);
  EXPECT_EQ(j["error"]["code"], "wrong_mode");
  EXPECT_EQ(j["error"]["message"], "set idle first");
  // An error is sent even for a request without id: the client must learn of it.
  const auto no_id = encode_reply(LoopReply{3, std::nullopt, Answer{ReplyError{ErrorCode::forbidden, "lease"}}}, context());
  ASSERT_TRUE(no_id.has_value());
  EXPECT_EQ((*no_id)["error"]["code"], "forbidden");
}

TEST(ReplyEncoder, ASuccessWithoutIdSendsNothing) {
  EXPECT_FALSE(encode_reply(LoopReply{3, std::nullopt, Answer{NoiseResult{0.5}}}, context()).has_value());
}

TEST(ReplyEncoder, AnEventIsItsProtocolEvent) {
  const auto line = encode_reply(LoopReply{0, std::nullopt, proto::ServerEvent{proto::StoreFaultEvent{"disk full"}}},
                                 context());
  ASSERT_TRUE(line.has_value());
  EXPECT_EQ((*line)["type"], "event");
  EXPECT_EQ((*line)["event"], "store_fault");
}

TEST(ReplyEncoder, ASessionListLongerThanALineKeepsTheNewestAndPointsToTheRest) {
  SessionListResult list;
  for (std::int64_t id = 1; id <= 20; ++id) list.sessions.push_back(session(id, 400));
  list.current = 20;
  // Each session object is about 650 bytes: a 4 KiB line holds a few of them.
  const Json r = result_json(Answer{list}, context(4096));
  ASSERT_GT(r["sessions"].size(), 0u);
  ASSERT_LT(r["sessions"].size(), 20u);
  EXPECT_EQ(r["sessions"].back()["id"], 20);  // oldest first, ending with the newest
  EXPECT_TRUE(r["more"]);
  EXPECT_EQ(r["next_before"], r["sessions"].front()["id"]);
  const Json whole{{"type", "reply"}, {"id", 1}, {"result", r}};
  EXPECT_LE(whole.dump().size(), 4096u);
  // All fit: no more, no next_before.
  list.sessions.resize(2);
  const Json all = result_json(Answer{list}, context());
  EXPECT_EQ(all["sessions"].size(), 2u);
  EXPECT_FALSE(all["more"]);
  EXPECT_TRUE(all["next_before"].is_null());
  // One session larger than the line still goes, or paging would stall.
  SessionListResult huge;
  huge.sessions.push_back(session(9, 8000));
  EXPECT_EQ(result_json(Answer{huge}, context(2048))["sessions"].size(), 1u);
}

TEST(ReplyError, ALowerLayersCodePassesOnlyWhereTheCallSiteListsIt) {
  const common::Error no_samples{"no_samples", "teach first"};
  EXPECT_EQ(reply_error(no_samples, ErrorCode::internal, {ErrorCode::no_samples}).code, ErrorCode::no_samples);
  // Spelt like a protocol code but not listed here: the fallback.
  EXPECT_EQ(reply_error(no_samples, ErrorCode::retrain_failed, {ErrorCode::no_session}).code, ErrorCode::retrain_failed);
  // Not a protocol code at all ("io" of the file layer): the fallback, message kept.
  const ReplyError io = reply_error(common::Error{"io", "model.json: cannot open"}, ErrorCode::model_io);
  EXPECT_EQ(io.code, ErrorCode::model_io);
  EXPECT_EQ(io.message, "model.json: cannot open");
}

TEST(ReplyError, TheDatabasesOwnCodesAreKnownByName) {
  for (const char* code : {"db_locked", "db_readonly", "db_full", "db_corrupt", "db_cantopen", "db_io", "db_error", "db_version"}) {
    EXPECT_TRUE(store::sql::is_database_error(common::Error{code, ""})) << code;
  }
  // Only those: a session's own failure is not the file's.
  for (const char* code : {"no_session", "no_samples", "bad_model", "db_", "db"}) {
    EXPECT_FALSE(store::sql::is_database_error(common::Error{code, ""})) << code;
  }
}

}  // namespace
}  // namespace obms

// proto::ErrorCode against its wire strings and against PROTOCOL.md's
// error-code table, which is parsed here so the spec cannot drift from the
// enum (OBMS_SOURCE_DIR is set by obms_test()).

#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "proto/errors.hpp"
#include "proto/protocol.hpp"

namespace {

using proto::ErrorCode;

std::string trim(std::string s) {
  const auto b = s.find_first_not_of(" \t");
  const auto e = s.find_last_not_of(" \t");
  return b == std::string::npos ? std::string() : s.substr(b, e - b + 1);
}

std::vector<std::string> cells(const std::string& row) {
  std::vector<std::string> out;
  std::stringstream in(row);
  std::string cell;
  std::getline(in, cell, '|');  // before the leading '|'
  while (std::getline(in, cell, '|')) out.push_back(trim(cell));
  if (!out.empty() && out.back().empty()) out.pop_back();  // after the trailing '|'
  return out;
}

struct DocRow {
  std::string connection;  // the "connection" cell as written
  int line = 0;            // where, for failure messages
};

// The rows of the table under "### Error codes": code (without backticks) ->
// row. Fails the test on a malformed or duplicated row.
std::map<std::string, DocRow> documented_codes() {
  const std::string path = std::string(OBMS_SOURCE_DIR) + "/proto/PROTOCOL.md";
  std::ifstream in(path);
  EXPECT_TRUE(in) << "cannot read " << path;
  std::map<std::string, DocRow> rows;
  std::string line;
  int n = 0;
  bool in_section = false;
  bool in_table = false;
  while (std::getline(in, line)) {
    ++n;
    if (line.rfind("### Error codes", 0) == 0) {
      in_section = true;
      continue;
    }
    if (!in_section) continue;
    if (line.rfind("#", 0) == 0) break;  // the next heading ends the section
    if (line.rfind("|", 0) != 0) {
      if (in_table) break;  // the first table ends at its first non-row line
      continue;
    }
    in_table = true;
    const auto c = cells(line);
    if (c.empty() || c[0] == "code" || c[0].rfind("---", 0) == 0) continue;  // header and separator
    EXPECT_EQ(c.size(), 4u) << path << ":" << n << ": expected | code | sent when | id | connection |";
    const std::string& code = c[0];
    EXPECT_TRUE(code.size() > 2 && code.front() == '`' && code.back() == '`')
        << path << ":" << n << ": the code must be in backticks: " << code;
    const std::string bare = code.size() > 2 ? code.substr(1, code.size() - 2) : code;
    EXPECT_FALSE(rows.count(bare)) << path << ":" << n << ": " << bare << " is listed twice";
    rows[bare] = DocRow{c.size() == 4 ? c[3] : std::string(), n};
  }
  EXPECT_TRUE(in_table) << path << ": no table under '### Error codes'";
  return rows;
}

TEST(ErrorCode, EveryEnumeratorRoundTripsThroughItsWireString) {
  std::set<std::string_view> seen;
  for (std::size_t i = 0; i < proto::kAllErrorCodes.size(); ++i) {
    const ErrorCode c = proto::kAllErrorCodes[i];
    // kAllErrorCodes lists the enumerators in declaration order, once each.
    EXPECT_EQ(static_cast<std::size_t>(c), i);
    const std::string_view wire = proto::to_string(c);
    EXPECT_TRUE(seen.insert(wire).second) << wire << " is the wire string of two enumerators";
    const auto back = proto::error_code_from_string(wire);
    ASSERT_TRUE(back) << wire;
    EXPECT_EQ(*back, c) << wire;
  }
}

TEST(ErrorCode, StringsThatAreNotSentCodesAreRejected) {
  EXPECT_FALSE(proto::error_code_from_string(""));
  EXPECT_FALSE(proto::error_code_from_string("BAD_JSON"));  // case matters on the wire
  EXPECT_FALSE(proto::error_code_from_string("bad_json "));
  // The client library's own codes are never sent by a server.
  EXPECT_FALSE(proto::error_code_from_string(proto::code::connect_failed));
  EXPECT_FALSE(proto::error_code_from_string(proto::code::timeout));
  EXPECT_FALSE(proto::error_code_from_string(proto::code::disconnected));
}

TEST(ErrorCode, StringConstantsNameTheirOwnEnumerator) {
  // proto::code:: is what obms uses today; each must map back to the
  // enumerator of the same name (a swapped pair would still compile).
  const std::vector<std::pair<std::string_view, ErrorCode>> pairs = {
      {proto::code::bad_json, ErrorCode::bad_json},
      {proto::code::bad_message, ErrorCode::bad_message},
      {proto::code::unknown_type, ErrorCode::unknown_type},
      {proto::code::missing_field, ErrorCode::missing_field},
      {proto::code::bad_field, ErrorCode::bad_field},
      {proto::code::line_too_long, ErrorCode::line_too_long},
      {proto::code::not_ready, ErrorCode::not_ready},
      {proto::code::bad_version, ErrorCode::bad_version},
      {proto::code::auth_failed, ErrorCode::auth_failed},
      {proto::code::handshake_timeout, ErrorCode::handshake_timeout},
      {proto::code::lease_held, ErrorCode::lease_held},
      {proto::code::too_many_clients, ErrorCode::too_many_clients},
      {proto::code::shutting_down, ErrorCode::shutting_down},
      {proto::code::send_queue_overflow, ErrorCode::send_queue_overflow},
      {proto::code::forbidden, ErrorCode::forbidden},
      {proto::code::illegal_transition, ErrorCode::illegal_transition},
      {proto::code::wrong_mode, ErrorCode::wrong_mode},
      {proto::code::stale_command, ErrorCode::stale_command},
      {proto::code::late_command, ErrorCode::late_command},
      {proto::code::neutral_required, ErrorCode::neutral_required},
      {proto::code::no_model, ErrorCode::no_model},
      {proto::code::bumper_pressed, ErrorCode::bumper_pressed},
      {proto::code::hal_fault, ErrorCode::hal_fault},
      {proto::code::not_simulated, ErrorCode::not_simulated},
      {proto::code::not_lockstep, ErrorCode::not_lockstep},
      {proto::code::bad_tick, ErrorCode::bad_tick},
      {proto::code::model_io, ErrorCode::model_io},
      {proto::code::bad_model, ErrorCode::bad_model},
      {proto::code::no_samples, ErrorCode::no_samples},
      {proto::code::ill_conditioned, ErrorCode::ill_conditioned},
      {proto::code::no_store, ErrorCode::no_store},
      {proto::code::no_session, ErrorCode::no_session},
      {proto::code::store_fault, ErrorCode::store_fault},
      {proto::code::busy, ErrorCode::busy},
      {proto::code::retrain_failed, ErrorCode::retrain_failed},
      {proto::code::battery_low, ErrorCode::battery_low},
      {proto::code::internal, ErrorCode::internal},
  };
  EXPECT_EQ(pairs.size(), proto::kAllErrorCodes.size());
  for (const auto& [wire, c] : pairs) {
    const auto back = proto::error_code_from_string(wire);
    ASSERT_TRUE(back) << wire;
    EXPECT_EQ(*back, c) << wire;
  }
}

TEST(ErrorCode, ProtocolMdListsExactlyTheEnumsCodes) {
  const auto doc = documented_codes();
  std::set<std::string> in_doc;
  for (const auto& [code, row] : doc) in_doc.insert(code);
  std::set<std::string> in_enum;
  for (const ErrorCode c : proto::kAllErrorCodes) in_enum.insert(std::string(proto::to_string(c)));
  for (const auto& c : in_enum) EXPECT_TRUE(in_doc.count(c)) << c << " is sent but PROTOCOL.md does not list it";
  for (const auto& c : in_doc) EXPECT_TRUE(in_enum.count(c)) << c << " is in PROTOCOL.md but not in proto::ErrorCode";
}

TEST(ErrorCode, ProtocolMdConnectionColumnMatchesClosesConnection) {
  const auto doc = documented_codes();
  for (const ErrorCode c : proto::kAllErrorCodes) {
    const auto it = doc.find(std::string(proto::to_string(c)));
    if (it == doc.end()) continue;  // reported by ProtocolMdListsExactlyTheEnumsCodes
    const std::string& cell = it->second.connection;
    // "**closed**" = always closed; "survives ..." (possibly "closed in hello") otherwise.
    const bool always_closed = cell == "**closed**";
    EXPECT_TRUE(always_closed || cell.rfind("survives", 0) == 0)
        << "PROTOCOL.md:" << it->second.line << ": connection cell '" << cell << "'";
    EXPECT_EQ(proto::closes_connection(c), always_closed)
        << proto::to_string(c) << " (PROTOCOL.md:" << it->second.line << " says '" << cell << "')";
  }
}

}  // namespace

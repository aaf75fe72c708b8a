#include "store/episode_report.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>

namespace store {

namespace {

double round_to(double v, double step) { return std::round(v / step) * step; }

}  // namespace

std::array<double, 2> wilson_interval(std::uint32_t successes, std::uint32_t n) noexcept {
  if (n == 0) return {0.0, 1.0};
  constexpr double z = 1.959963984540054;  // the 97.5 % quantile of the normal distribution
  const double p = static_cast<double>(successes) / n;
  const double z2n = z * z / n;
  const double centre = (p + z2n / 2.0) / (1.0 + z2n);
  const double half = z * std::sqrt(p * (1.0 - p) / n + z2n / (4.0 * n)) / (1.0 + z2n);
  return {std::max(0.0, centre - half), std::min(1.0, centre + half)};
}

void count_episodes(SessionReport& r) {
  r.demos = r.discarded = r.units_after_demos = r.trials = r.successes = r.takeovers = r.corrections = 0;
  r.rounds.clear();
  // Counts, and rounds: consecutive trials of one network (a demonstration
  // or a correction kept in between starts the next round).
  bool learned_since_round = true;
  bool seen_trial = false;
  for (auto& e : r.episodes) {
    const EpisodeRow& row = e.row;
    const bool ended = row.end_tick.has_value();
    if (row.kind == "demonstration" || row.kind == "correction") {
      if (row.discarded) {
        ++r.discarded;
        continue;
      }
      if (!ended) continue;
      if (row.kind == "demonstration") {
        ++r.demos;
        if (!seen_trial) r.units_after_demos = row.units_end.value_or(row.units_start);
      } else {
        ++r.corrections;
      }
      learned_since_round = true;
      continue;
    }
    if (row.kind != "trial" || !ended) continue;
    seen_trial = true;
    if (learned_since_round || r.rounds.empty()) {
      RoundSummary next;
      next.round = static_cast<int>(r.rounds.size());
      next.units = row.units_start;
      r.rounds.push_back(next);
      learned_since_round = false;
    }
    RoundSummary& round = r.rounds.back();
    e.round = round.round;
    ++round.trials;
    ++r.trials;
    if (row.outcome == "success") {
      ++round.successes;
      ++r.successes;
    }
    if (row.reason == "takeover") ++r.takeovers;
  }
  for (auto& round : r.rounds) {
    round.success_rate = round.trials == 0 ? 0.0 : static_cast<double>(round.successes) / round.trials;
    round.interval = wilson_interval(round.successes, round.trials);
  }
  r.success_rate = r.trials == 0 ? 0.0 : static_cast<double>(r.successes) / r.trials;
  r.interval = wilson_interval(r.successes, r.trials);
}

common::Result<SessionReport> session_report(Reader& reader, SessionId session) {
  auto info = reader.session(session);
  if (!info) return info.error();
  auto rows = reader.episodes(session);
  if (!rows) return rows.error();
  SessionReport r;
  r.session = session;
  r.sessions = {session};
  for (auto& row : *rows) {
    EpisodeSummary e;
    e.row = std::move(row);
    if (e.row.end_t) e.duration_s = common::to_seconds(*e.row.end_t - e.row.start_t);
    r.episodes.push_back(std::move(e));
  }
  // One pass over the samples: each episode's path, and the growth.
  auto cursor = reader.samples(session);
  if (!cursor) return cursor.error();
  std::size_t at = 0;  // the episode the next samples may belong to (both in tick order)
  std::optional<std::uint32_t> last_units;
  auto walked = cursor->for_each([&](const Sample& s) -> common::Result<void> {
    if (!last_units || *last_units != s.units) r.growth.push_back({s.tick, s.units});
    last_units = s.units;
    r.units = s.units;
    while (at < r.episodes.size() && r.episodes[at].row.end_tick && s.tick > *r.episodes[at].row.end_tick) ++at;
    if (at == r.episodes.size() || s.tick < r.episodes[at].row.start_tick || !s.pose) return {};
    auto& path = r.episodes[at].path;
    const std::array<double, 2> p{s.pose->x_m, s.pose->y_m};
    if (path.empty() || std::hypot(p[0] - path.back()[0], p[1] - path.back()[1]) >= 0.05) path.push_back(p);
    return {};
  });
  if (!walked) return walked.error();

  count_episodes(r);
  return r;
}

common::Result<SessionReport> session_report(Reader& reader, const std::vector<SessionId>& sessions) {
  if (sessions.empty()) return common::fail("no_session", "no session to report on");
  SessionReport all;
  std::uint64_t tick_offset = 0;
  for (const SessionId id : sessions) {
    auto one = session_report(reader, id);
    if (!one) return common::fail(one.error().code, "session " + std::to_string(id) + ": " + one.error().message);
    std::uint64_t last_tick = 0;
    for (const auto& g : one->growth) {
      all.growth.push_back({g[0] + tick_offset, g[1]});
      last_tick = g[0];
    }
    for (auto& e : one->episodes) {
      if (e.row.end_tick) last_tick = std::max(last_tick, *e.row.end_tick);
      all.episodes.push_back(std::move(e));
    }
    tick_offset += last_tick + 1;
    if (!one->growth.empty()) all.units = one->units;
    all.sessions.push_back(id);
  }
  all.session = sessions.front();
  count_episodes(all);
  return all;
}

namespace {

nlohmann::json summary_object(const SessionReport& r) {
  using Json = nlohmann::json;
  Json rounds = Json::array();
  for (const auto& rr : r.rounds) {
    rounds.push_back(Json{{"round", rr.round},
                          {"units", rr.units},
                          {"trials", rr.trials},
                          {"successes", rr.successes},
                          {"success_rate", rr.success_rate},
                          {"success_interval", {rr.interval[0], rr.interval[1]}}});
  }
  return Json{{"session", r.session},
              {"sessions", r.sessions},
              {"demos", r.demos},
              {"discarded", r.discarded},
              {"units_after_demos", r.units_after_demos},
              {"units", r.units},
              {"trials_total", r.trials},
              {"successes", r.successes},
              {"takeovers", r.takeovers},
              {"corrections", r.corrections},
              {"success_rate", r.success_rate},
              {"success_interval", {r.interval[0], r.interval[1]}},
              {"rounds", std::move(rounds)}};
}

}  // namespace

std::string report_summary_json(const SessionReport& r) { return summary_object(r).dump(); }

std::string report_json(const SessionReport& r) {
  using Json = nlohmann::json;
  auto opt = [](const auto& v) { return v ? Json(*v) : Json(nullptr); };
  Json trials = Json::array();
  Json runs = Json::array();
  for (const auto& e : r.episodes) {
    const EpisodeRow& row = e.row;
    Json path = Json::array();
    for (const auto& p : e.path) path.push_back({round_to(p[0], 0.001), round_to(p[1], 0.001)});
    Json start_pose = nullptr;
    if (row.start_pose) {
      start_pose = Json{{"x", row.start_pose->x_m}, {"y", row.start_pose->y_m},
                        {"heading_deg", row.start_pose->heading_rad * 180.0 / M_PI}};
    }
    Json j{{"id", row.id},
           {"kind", row.kind},
           {"parent", opt(row.parent_id)},
           {"operator", row.operator_name},
           {"start_tick", row.start_tick},
           {"end_tick", opt(row.end_tick)},
           {"duration_s", round_to(e.duration_s, 0.01)},
           {"start_pose", std::move(start_pose)},
           {"units_start", row.units_start},
           {"units_after", opt(row.units_end)},
           {"outcome", row.outcome.empty() ? Json(nullptr) : Json(row.outcome)},
           {"reason", row.reason},
           {"note", row.note},
           {"discarded", row.discarded},
           {"path", std::move(path)}};
    if (row.kind == "trial" && e.round >= 0) {
      j["round"] = e.round;
      j["success"] = row.outcome == "success";
      trials.push_back(j);
    }
    runs.push_back(std::move(j));
  }
  Json growth = Json::array();
  for (const auto& g : r.growth) growth.push_back({g[0], g[1]});
  Json out = summary_object(r);
  out["trials"] = std::move(trials);
  out["runs"] = std::move(runs);
  out["growth"] = std::move(growth);
  return out.dump(2);
}

namespace {

common::Result<void> write_whole(const std::filesystem::path& path, const std::string& text) {
  const std::string tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out.flush()) return common::fail("io", "cannot write " + tmp);
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  if (ec) return common::fail("io", "cannot rename " + tmp + " to " + path.string() + ": " + ec.message());
  return {};
}

}  // namespace

common::Result<void> write_report_data(const SessionReport& r, const std::string& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return common::fail("io", "cannot create the directory " + dir + ": " + ec.message());
  std::string paths = "episode,kind,outcome,round,point,x_m,y_m\n";
  char line[160];
  for (const auto& e : r.episodes) {
    for (std::size_t i = 0; i < e.path.size(); ++i) {
      std::snprintf(line, sizeof line, "%lld,%s,%s,%d,%zu,%.3f,%.3f\n", static_cast<long long>(e.row.id),
                    e.row.kind.c_str(), e.row.outcome.c_str(), e.round, i, e.path[i][0], e.path[i][1]);
      paths += line;
    }
  }
  std::string growth = "tick,units\n";
  for (const auto& g : r.growth) {
    growth += std::to_string(g[0]) + "," + std::to_string(g[1]) + "\n";
  }
  const std::filesystem::path base(dir);
  if (auto w = write_whole(base / "paths.csv", paths); !w) return w;
  if (auto w = write_whole(base / "growth.csv", growth); !w) return w;
  return write_whole(base / "report.json", report_json(r) + "\n");
}

std::string report_tables(const SessionReport& r) {
  std::string out;
  char line[256];
  if (r.sessions.size() > 1) {
    out += "sessions " + std::to_string(r.sessions.front()) + " to " + std::to_string(r.sessions.back()) + " (" +
           std::to_string(r.sessions.size()) + ") as one study, from ";
  }
  std::snprintf(line, sizeof line,
                "session %lld: %u demonstrations (%u discarded), %u units after them; %u trials, %u successes "
                "(%.0f %%, 95 %% interval %.0f-%.0f %%), %u taken over, %u corrections; %u units at the end\n\n",
                static_cast<long long>(r.session), r.demos, r.discarded, r.units_after_demos, r.trials, r.successes,
                100.0 * r.success_rate, 100.0 * r.interval[0], 100.0 * r.interval[1], r.takeovers, r.corrections,
                r.units);
  out += line;
  std::snprintf(line, sizeof line, "%5s  %-13s  %6s  %9s  %9s  %8s  %6s  %-8s  %-9s  %s\n", "id", "kind", "parent",
                "start", "end", "time [s]", "units", "outcome", "reason", "note");
  out += line;
  for (const auto& e : r.episodes) {
    const EpisodeRow& row = e.row;
    const std::string parent = row.parent_id ? std::to_string(*row.parent_id) : "-";
    const std::string end = row.end_tick ? std::to_string(*row.end_tick) : "open";
    const std::string units = std::to_string(row.units_end.value_or(row.units_start));
    const std::string outcome = row.outcome.empty() ? "-" : row.outcome + (row.discarded ? "*" : "");
    std::snprintf(line, sizeof line, "%5lld  %-13s  %6s  %9llu  %9s  %8.1f  %6s  %-8s  %-9s  %s\n",
                  static_cast<long long>(row.id), row.kind.c_str(), parent.c_str(),
                  static_cast<unsigned long long>(row.start_tick), end.c_str(), e.duration_s, units.c_str(),
                  outcome.c_str(), row.reason.empty() ? "-" : row.reason.c_str(), row.note.c_str());
    out += line;
  }
  if (r.discarded > 0) out += "(* discarded: its learning was undone)\n";
  if (!r.rounds.empty()) {
    out += "\n";
    std::snprintf(line, sizeof line, "%5s  %6s  %6s  %9s  %8s  %s\n", "round", "units", "trials", "successes", "rate",
                  "95 % interval");
    out += line;
    for (const auto& rr : r.rounds) {
      std::snprintf(line, sizeof line, "%5d  %6u  %6u  %9u  %7.0f%%  %.0f-%.0f %%\n", rr.round, rr.units, rr.trials,
                    rr.successes, 100.0 * rr.success_rate, 100.0 * rr.interval[0], 100.0 * rr.interval[1]);
      out += line;
    }
  }
  return out;
}

}  // namespace store

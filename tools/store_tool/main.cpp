// obms-store: inspect, check, export and retrain from the sensory-motor
// database (store/SCHEMA.md).
//   obms-store list    --db FILE [--models]
//   obms-store export  SESSION --db FILE -o OUT.csv     (-o - for stdout)
//   obms-store export  SESSION --db FILE --format mcap -o OUT.mcap   (Foxglove's channels)
//   obms-store export  SESSION --db FILE --episodes -o OUT.csv   (the session's episodes)
//   obms-store report  SESSION|FIRST-LAST --db FILE [--json]    (demonstrations, trials, success rate, rounds)
//   obms-store check   --db FILE
//   obms-store migrate --db FILE
//   obms-store retrain --db FILE --session N [--session M ...] [--preset paper|platt|teach]
//                      [--set NAME=VALUE ...] [--fresh] [--[no-]consolidate] [--record NAME] -o MODEL.json
// Exit status: 0 done, 1 error (message on stderr), 2 check found problems.

// GCC 12 at -O2 reports a null dereference inside CLI11's inlined string
// handling (a false positive in a system header); silence it for this file.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/version.hpp"
#include "common/logging.hpp"
#include "learn/model.hpp"
#include "store/csv.hpp"
#include "store/episode_report.hpp"
#include "tools/store_tool/mcap_export.hpp"
#include "store/reader.hpp"
#include "store/retrain.hpp"
#include "store/schema.hpp"
#include "store/store.hpp"

namespace {

int report(const common::Error& e) {
  std::cerr << "obms-store: error: " << e.message << " [" << e.code << "]\n";
  return 1;
}

std::string seconds_text(std::optional<common::Duration> a, std::optional<common::Duration> b) {
  if (!a || !b) return "-";
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f", common::to_seconds(*b - *a));
  return buf;
}

int list(const std::string& db, bool models) {
  auto r = store::Reader::open(db);
  if (!r) return report(r.error());
  if (models) {
    auto all = r->models();
    if (!all) return report(all.error());
    std::printf("%4s  %-24s  %6s  %-10s  %s\n", "id", "created (UTC)", "units", "trained on", "name");
    for (const auto& m : *all) {
      std::string on;
      for (auto s : m.trained_on) on += (on.empty() ? "" : ",") + std::to_string(s);
      std::printf("%4lld  %-24s  %6u  %-10s  %s\n", static_cast<long long>(m.id), m.created_utc.c_str(), m.units,
                  on.empty() ? "-" : on.c_str(), m.name.c_str());
    }
    return 0;
  }
  auto all = r->sessions();
  if (!all) return report(all.error());
  std::printf("%4s  %-24s  %-9s  %-12s  %8s  %8s  %8s  %-24s  %s\n", "id", "start (UTC)", "state", "operator",
              "samples", "learning", "span_s", "modes", "note");
  for (const auto& s : *all) {
    std::string modes;
    for (const auto& m : s.modes_seen) modes += (modes.empty() ? "" : ",") + m;
    std::printf("%4lld  %-24s  %-9s  %-12s  %8llu  %8llu  %8s  %-24s  %s\n", static_cast<long long>(s.id),
                s.start_utc.c_str(), s.end_utc ? "ended" : "unended", s.operator_name.empty() ? "-" : s.operator_name.c_str(),
                static_cast<unsigned long long>(s.sample_count), static_cast<unsigned long long>(s.learning_samples),
                seconds_text(s.first_t, s.last_t).c_str(), modes.empty() ? "-" : modes.c_str(), s.note.c_str());
  }
  return 0;
}

int export_mcap_file(const std::string& db, store::SessionId id, const std::string& out_path, std::size_t chunk_bytes,
                     const std::string& profile, const std::string& compression) {
  const auto c = compression == "none"  ? store::McapCompression::none
                 : compression == "lz4" ? store::McapCompression::lz4
                                        : store::McapCompression::zstd;
  auto mcap = store_tool::export_mcap(db, id, chunk_bytes,
                                      profile == "ros2" ? store_tool::McapProfile::ros2 : store_tool::McapProfile::foxglove, c);
  if (!mcap) return report(mcap.error());
  if (out_path == "-") {
    std::cout.write(mcap->bytes.data(), static_cast<std::streamsize>(mcap->bytes.size()));
    return std::cout ? 0 : report(common::fail("io", "cannot write to stdout"));
  }
  // Beside the target, then renamed: a failed export leaves no half file.
  const std::string tmp = out_path + ".part";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out.write(mcap->bytes.data(), static_cast<std::streamsize>(mcap->bytes.size()));
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      return report(common::fail("io", "cannot write " + tmp));
    }
  }
  if (std::rename(tmp.c_str(), out_path.c_str()) != 0) {
    std::remove(tmp.c_str());
    return report(common::fail("io", "cannot rename to " + out_path));
  }
  std::cerr << "obms-store: session " << id << ": " << mcap->samples << " samples, " << mcap->events << " events and "
            << mcap->frames << " camera frames written to " << out_path << " (MCAP, profile " << profile << ", " << compression << ", "
            << mcap->bytes.size() << " bytes):";
  for (const auto& [topic, n] : mcap->per_topic) std::cerr << " " << topic << " " << n;
  std::cerr << "\n";
  return 0;
}

// "N" or "FIRST-LAST": the sessions of the file from FIRST to LAST (a study
// recorded over several starts of obms, as an experiment run is).
common::Result<std::vector<store::SessionId>> report_sessions(store::Reader& reader, const std::string& spec) {
  const auto bad = [&] {
    return common::fail("usage", "SESSION \"" + spec + "\": expected a session id N or a range FIRST-LAST (see list)");
  };
  const auto number = [](const std::string& text) -> std::optional<store::SessionId> {
    if (text.empty() || text.size() > 18 || text.find_first_not_of("0123456789") != std::string::npos) return std::nullopt;
    return static_cast<store::SessionId>(std::stoll(text));
  };
  const auto dash = spec.find('-');
  const auto first = number(spec.substr(0, dash));
  const auto last = dash == std::string::npos ? first : number(spec.substr(dash + 1));
  if (!first || !last || *last < *first) return bad();
  if (*first == *last) return std::vector<store::SessionId>{*first};
  auto all = reader.sessions();
  if (!all) return all.error();
  std::vector<store::SessionId> ids;
  for (const auto& s : *all) {
    if (s.id >= *first && s.id <= *last) ids.push_back(s.id);
  }
  if (ids.empty()) {
    return common::fail("no_session", "no session from " + std::to_string(*first) + " to " + std::to_string(*last) +
                                          " in " + "the file (see list)");
  }
  return ids;
}

int session_report(const std::string& db, const std::string& spec, bool json, const std::string& plots) {
  auto reader = store::Reader::open(db);
  if (!reader) return report(reader.error());
  auto ids = report_sessions(*reader, spec);
  if (!ids) return report(ids.error());
  auto r = ids->size() == 1 ? store::session_report(*reader, ids->front()) : store::session_report(*reader, *ids);
  if (!r) return report(r.error());
  if (!plots.empty()) {
    if (auto w = store::write_report_data(*r, plots); !w) return report(w.error());
  }
  std::fputs((json ? store::report_json(*r) + "\n" : store::report_tables(*r)).c_str(), stdout);
  return 0;
}

int export_session(const std::string& db, store::SessionId id, const std::string& out_path, bool episodes = false) {
  auto write = [&](std::ostream& out) {
    return episodes ? store::export_episodes_csv(db, id, out) : store::export_csv(db, id, out);
  };
  if (out_path == "-") {
    auto rows = write(std::cout);
    if (!rows) return report(rows.error());
    return 0;
  }
  // Write beside the target and rename, so a failed export leaves no half file.
  const std::string tmp = out_path + ".part";
  std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
  if (!out) return report(common::fail("io", "cannot write " + tmp));
  auto rows = write(out);
  out.close();
  if (!rows || !out) {
    std::remove(tmp.c_str());
    return report(rows ? common::fail("io", "cannot write " + tmp) : rows.error());
  }
  if (std::rename(tmp.c_str(), out_path.c_str()) != 0) return report(common::fail("io", "cannot rename to " + out_path));
  std::cerr << "obms-store: session " << id << ": " << *rows << (episodes ? " episodes" : " samples") << " written to "
            << out_path << "\n";
  return 0;
}

int check(const std::string& db) {
  auto r = store::Reader::open(db);
  if (!r) return report(r.error());
  int problems = 0;
  std::printf("%s: schema version %d (this build writes %d)\n", db.c_str(), r->schema_version(),
              store::schema::kCurrentVersion);
  auto findings = r->integrity_check();
  if (!findings) return report(findings.error());
  if (findings->empty()) {
    std::printf("integrity_check: ok\n");
  } else {
    for (const auto& f : *findings) std::printf("integrity_check: %s\n", f.c_str());
    ++problems;
  }
  auto sessions = r->sessions();
  if (!sessions) return report(sessions.error());
  for (const auto& s : *sessions) {
    // Ticks are contiguous unless samples were dropped (overflow, failed
    // writes); a crash only ever loses the tail.
    const std::uint64_t span = s.sample_count == 0 ? 0 : *s.last_tick - *s.first_tick + 1;
    const std::uint64_t missing = span - s.sample_count;
    std::printf("session %lld: %llu samples, ticks %s, %s%s\n", static_cast<long long>(s.id),
                static_cast<unsigned long long>(s.sample_count),
                s.sample_count == 0 ? "-" : (std::to_string(*s.first_tick) + ".." + std::to_string(*s.last_tick)).c_str(),
                missing == 0 ? "contiguous" : (std::to_string(missing) + " ticks missing").c_str(),
                s.end_utc ? "" : ", not ended (still recording, or the recorder died)");
  }
  return problems == 0 ? 0 : 2;
}

int migrate(const std::string& db) {
  {
    auto r = store::Reader::open(db);
    if (!r) return report(r.error());
    std::printf("%s: schema version %d\n", db.c_str(), r->schema_version());
  }
  auto s = store::Store::open(db);
  if (!s) return report(s.error());
  std::printf("%s: now schema version %d\n", db.c_str(), store::schema::kCurrentVersion);
  return 0;
}

struct RetrainArgs {
  std::string db;
  std::vector<store::SessionId> sessions;
  std::string preset;
  std::vector<std::string> sets;
  bool fresh = false;
  std::optional<bool> consolidate;
  std::string record;
  std::string out;
};

int retrain(const RetrainArgs& a) {
  store::RetrainRequest req;
  req.sessions = a.sessions;
  req.fresh = a.fresh;
  if (!a.preset.empty() || !a.sets.empty()) {
    // --set alone starts from the project's default preset, teach.
    auto base = learn::RanParams::preset(a.preset.empty() ? "teach" : a.preset);
    if (!base) return report(base.error());
    learn::RanParams p = *base;
    for (const auto& kv : a.sets) {
      const auto eq = kv.find('=');
      if (eq == std::string::npos || eq == 0) {
        return report(common::fail("usage", "--set takes NAME=VALUE, got \"" + kv + "\""));
      }
      if (auto r = p.set(kv.substr(0, eq), std::string_view(kv).substr(eq + 1)); !r) return report(r.error());
    }
    req.params = p;
  }
  // Reproducing the recorded run adds nothing; a retrain under (new)
  // parameters that keep samples ends with a refit unless told otherwise.
  req.consolidate = a.consolidate.value_or(req.params && req.params->keep_samples > 0);
  auto r = store::retrain(a.db, req);
  if (!r) return report(r.error());
  if (auto w = learn::save_model(r->model, a.out); !w) return report(w.error());
  std::cerr << "obms-store: " << r->observations << " observations (" << r->skipped << " skipped, " << r->resets
            << " recorded resets, " << r->consolidations << " consolidations), " << r->model.network.units()
            << " units -> " << a.out << "\n";
  if (!a.record.empty()) {
    auto text = learn::model_to_string(r->model);
    if (!text) return report(text.error());
    auto s = store::Store::open(a.db);
    if (!s) return report(s.error());
    auto id = (*s)->save_model({a.record, *text, static_cast<std::uint32_t>(r->model.network.units()), a.sessions,
                                std::nullopt});
    if (!id) return report(id.error());
    if (auto f = (*s)->flush(); !f) return report(f.error());
    std::cerr << "obms-store: recorded as model " << *id << " in " << a.db << "\n";
  }
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    common::setup_logging("warn");
    CLI::App app{"obms-store: the sensory-motor database (list, export, check, migrate, retrain)"};
    app.set_version_flag("--version", common::version_line("obms-store"));
    app.require_subcommand(1);
    std::string db;
    bool models = false;
    auto* list_cmd = app.add_subcommand("list", "list the sessions (or --models) of a database");
    list_cmd->add_option("--db", db, "database file")->required();
    list_cmd->add_flag("--models", models, "list the stored models instead");

    store::SessionId export_id = 0;
    std::string export_out;
    std::string export_format = "csv";
    auto* export_cmd = app.add_subcommand("export", "write one session as CSV (samples) or MCAP (Foxglove's channels)");
    export_cmd->add_option("--format", export_format, "csv (samples) or mcap (the Foxglove bridge's channels, proto/FOXGLOVE.md)")
        ->check(CLI::IsMember({"csv", "mcap"}));
    std::size_t chunk_bytes = 1 << 20;
    export_cmd->add_option("--chunk-bytes", chunk_bytes, "mcap: uncompressed chunk size [bytes] (default 1048576)")
        ->check(CLI::Range(std::size_t{1024}, std::size_t{1} << 30));
    std::string mcap_profile = "foxglove";
    export_cmd->add_option("--profile", mcap_profile,
                           "mcap: foxglove (the bridge's JSON channels) or ros2 (the ROS 2 topics as CDR with ros2msg schemas, "
                           "as rosbag2 writes them; ros2/README.md)")
        ->check(CLI::IsMember({"foxglove", "ros2"}));
    std::string mcap_compression = "zstd";
    export_cmd->add_option("--compression", mcap_compression, "mcap: chunk compression, zstd (default), lz4 or none")
        ->check(CLI::IsMember({"zstd", "lz4", "none"}));
    export_cmd->add_option("SESSION", export_id, "session id (see list)")->required();
    export_cmd->add_option("--db", db, "database file")->required();
    export_cmd->add_option("-o,--output", export_out, "output file, or - for stdout")->required();

    bool export_episodes = false;
    export_cmd->add_flag("--episodes", export_episodes, "csv: the session's episodes (SCHEMA.md table episodes) instead of its samples");

    std::string report_id;
    bool report_as_json = false;
    auto* report_cmd = app.add_subcommand(
        "report", "the teaching figures of a session: demonstrations, trials, success rate with interval, rounds");
    report_cmd->add_option("SESSION", report_id,
                           "session id (see list), or FIRST-LAST: those sessions as one study (an experiment run "
                           "records one session per start of obms)")
        ->required();
    report_cmd->add_option("--db", db, "database file")->required();
    std::string report_plots;
    report_cmd->add_option("--plots", report_plots,
                           "also write the figures' data into this directory: paths.csv, growth.csv, report.json "
                           "(draw them with tools/plots/episodes.py DIR)");
    report_cmd->add_flag("--json", report_as_json, "print JSON (the keys of tools/experiment's report where they mean the same)");

    auto* check_cmd = app.add_subcommand("check", "integrity check and per-session summary");
    check_cmd->add_option("--db", db, "database file")->required();

    auto* migrate_cmd = app.add_subcommand("migrate", "upgrade a database to this build's schema version");
    migrate_cmd->add_option("--db", db, "database file")->required();

    RetrainArgs ra;
    auto* retrain_cmd = app.add_subcommand("retrain", "train a RAN network from logged sessions");
    retrain_cmd->add_option("--db", ra.db, "database file")->required();
    retrain_cmd->add_option("--session", ra.sessions, "session id, in training order (repeatable)")->required();
    retrain_cmd->add_option("--preset", ra.preset,
                            "paper, platt or teach (default: the recorded parameters; teach when only --set is given)")
        ->check(CLI::IsMember({"paper", "platt"}));
    retrain_cmd->add_option("--set", ra.sets, "NAME=VALUE learner parameter over the preset (repeatable)");
    retrain_cmd->add_flag("--fresh", ra.fresh, "start from an empty network, not the recorded one");
    retrain_cmd->add_flag("--consolidate,!--no-consolidate", ra.consolidate,
                          "refit the output layer at the end (default: on with --preset/--set that keep samples)");
    retrain_cmd->add_option("--record", ra.record, "also store the model in the database under this name");
    retrain_cmd->add_option("-o,--output", ra.out, "model file to write")->required();

    CLI11_PARSE(app, argc, argv);
    if (list_cmd->parsed()) return list(db, models);
    if (export_cmd->parsed()) {
      return export_format == "mcap"
                 ? export_mcap_file(db, export_id, export_out, chunk_bytes, mcap_profile, mcap_compression)
                 : export_session(db, export_id, export_out, export_episodes);
    }
    if (report_cmd->parsed()) return session_report(db, report_id, report_as_json, report_plots);
    if (check_cmd->parsed()) return check(db);
    if (migrate_cmd->parsed()) return migrate(db);
    if (retrain_cmd->parsed()) return retrain(ra);
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "obms-store: error: " << e.what() << "\n";
    return 1;
  }
}

// crash-campaign (issue 15): kill -9 of obms at random moments while it
// records, saves models and retrains, and what survives each kill.
//
// One database and one model directory in a temporary directory, reused by
// every run, so each run also proves that obms reopens what the previous
// kill left. For each of --kills runs:
//   1. obms starts (simulator, --db, --model-dir); a monitor subscribes to
//      telemetry at the control rate, a control client turns learning on,
//      enters teleop and spins the robot in place at 20 Hz, and a second
//      thread of the same client loops over model_save (a fresh name, or
//      overwriting one file), retrain of recent sessions (overwriting one
//      file) and session_start;
//   2. at a random moment 0.5..6 s after the driving began, SIGKILL (three
//      times in four just after the worker sent a request: inside a write);
//   3. checks: `PRAGMA integrity_check` of the database says "ok"; every
//      model file in the model directory loads with learn::load_model (the
//      strict loader obms uses; its temporary files, ".NAME.tmp-XXXXXX",
//      are counted and skipped, as obms never loads them); and the samples
//      lost: the last tick the monitor saw in telemetry before the kill,
//      minus the last tick stored by this run (its sessions), times the control
//      period (0 when the store is ahead of what the monitor had received).
//      The monitor's last tick is what a client knew had happened; a tick
//      number is the same on the wire and in the database (both count from
//      obms's start), so the comparison needs no clock. Resolution: one tick.
// Fails when any database check fails, any model file does not load, obms
// does not start on the database, more than --max-loss-s (1.0) of samples
// were lost, or a request before the kill fails unexpectedly.
//
//   crash-campaign [--kills N] [--seed S] [--csv FILE] [--keep] [--obms PATH] [--world FILE]
// Bounded in time: each run lasts at most ~6 s of driving plus start-up and
// checks (about 10 s per kill here, 100 kills ~15 min).

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <signal.h>
#include <sqlite3.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "learn/model.hpp"
#include "proto/client.hpp"
#include "tools/experiment/daemon_process.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
namespace fs = std::filesystem;

struct Run {
  bool integrity_ok = false;
  std::string integrity;  // what integrity_check said when not "ok"
  int models_ok = 0;
  int models_bad = 0;
  int temp_files = 0;
  std::optional<double> loss_s;
  std::string during;     // what the worker was doing at the kill
  std::vector<std::string> failures;
};

// PRAGMA integrity_check, and the last tick stored by this run of obms: in
// the sessions from `session` (the first this run recorded; ids only grow)
// on. Each tick is stored once, in the session open at that tick, and a
// session_start just before the kill may have no sample stored yet, so the
// last sample of the run is looked for across its sessions.
void check_database(const fs::path& db, std::optional<std::uint64_t> session, std::optional<std::uint64_t> seen_tick,
                    double period_s, Run& run) {
  sqlite3* h = nullptr;
  if (sqlite3_open_v2(db.c_str(), &h, SQLITE_OPEN_READWRITE, nullptr) != SQLITE_OK) {
    run.failures.push_back("cannot open the database: " + std::string(h ? sqlite3_errmsg(h) : "?"));
    sqlite3_close(h);
    return;
  }
  sqlite3_busy_timeout(h, 5000);
  sqlite3_stmt* st = nullptr;
  std::string result;
  if (sqlite3_prepare_v2(h, "PRAGMA integrity_check", -1, &st, nullptr) == SQLITE_OK) {
    while (sqlite3_step(st) == SQLITE_ROW) {
      const auto* text = reinterpret_cast<const char*>(sqlite3_column_text(st, 0));
      result += (result.empty() ? "" : "; ") + std::string(text ? text : "");
    }
  } else {
    result = sqlite3_errmsg(h);
  }
  sqlite3_finalize(st);
  run.integrity_ok = result == "ok";
  if (!run.integrity_ok) {
    run.integrity = result;
    run.failures.push_back("integrity_check: " + result);
  }
  if (session && seen_tick &&
      sqlite3_prepare_v2(h, "SELECT max(tick) FROM samples WHERE session_id >= ?", -1, &st, nullptr) == SQLITE_OK) {
    sqlite3_bind_int64(st, 1, static_cast<sqlite3_int64>(*session));
    if (sqlite3_step(st) == SQLITE_ROW) {
      if (sqlite3_column_type(st, 0) == SQLITE_NULL) {
        run.loss_s = static_cast<double>(*seen_tick) * period_s;  // nothing of this run stored: all of it lost
      } else {
        const auto stored = static_cast<std::uint64_t>(sqlite3_column_int64(st, 0));
        run.loss_s = stored >= *seen_tick ? 0.0 : static_cast<double>(*seen_tick - stored) * period_s;
      }
    }
    sqlite3_finalize(st);
  }
  sqlite3_close(h);
}

void check_models(const fs::path& dir, Run& run) {
  for (const auto& entry : fs::directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = entry.path().filename().string();
    // learn::save_model's temporary: ".NAME.tmp-XXXXXX", renamed over NAME
    // once complete. A kill before the rename leaves it; it is never a model.
    if (name.starts_with(".") && name.find(".tmp-") != std::string::npos) {
      ++run.temp_files;
      continue;
    }
    if (auto m = learn::load_model(entry.path()); m) {
      ++run.models_ok;
    } else {
      ++run.models_bad;
      run.failures.push_back("model file does not load: " + m.error().message);
    }
  }
}

std::string beside_self(const std::string& name) {
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

struct Options {
  int kills = 100;
  std::uint64_t seed = 1;
  std::string csv;
  bool keep = false;
  double max_loss_s = 1.0;
  std::string obms = beside_self("obms");
  std::string world = "etc/worlds/corridor.json";
};

Run one_kill(const Options& o, int k, const fs::path& dir, std::mt19937_64& rng) {
  Run run;
  auto daemon = experiment::DaemonProcess::start(
      o.obms,
      {"--hal", "sim", "--world", o.world, "--db", (dir / "crash.db").string(), "--model-dir",
       (dir / "models").string(), "--listen", "127.0.0.1:0", "--seed", std::to_string(k + 1)},
      (dir / "obms.log").string(), 30s);
  if (!daemon) {
    run.failures.push_back("obms does not start on the database: " + daemon.error().message);
    return run;
  }
  proto::ClientOptions co;
  co.port = (*daemon)->port();
  co.timeout = 10s;
  co.role = proto::Role::monitor;
  co.name = "crash-watch";
  auto monitor = proto::Client::connect(co);
  co.role = proto::Role::control;
  co.name = "crash-operator";
  co.takeover = true;
  auto control = proto::Client::connect(co);
  if (!monitor || !control) {
    run.failures.push_back("cannot connect: " + (!monitor ? monitor.error().message : control.error().message));
    return run;
  }
  const double rate = (*monitor)->welcome().control_rate_hz;
  std::mutex seen_mutex;
  std::optional<std::uint64_t> seen_tick;
  std::optional<std::uint64_t> seen_session;  // the first (lowest) session of this run
  (*monitor)->on_telemetry([&](const proto::Telemetry& t) {
    std::lock_guard lock(seen_mutex);
    seen_tick = t.tick;
    if (t.session_id && (!seen_session || *t.session_id < *seen_session)) seen_session = t.session_id;
  });
  if (auto r = (*monitor)->subscribe(rate); !r) run.failures.push_back("subscribe: " + r.error().message);
  proto::Client& c = **control;
  if (auto r = c.set_learning(true); !r) run.failures.push_back("set_learning: " + r.error().message);
  if (auto r = c.set_mode("teleop"); !r) run.failures.push_back("set_mode: " + r.error().message);

  std::atomic<bool> killed{false};
  std::mutex during_mutex;
  std::string during = "driving";
  std::condition_variable during_cv;
  std::mutex fail_mutex;
  auto fail = [&](const std::string& what) {
    if (killed) return;  // after the kill every request fails: expected
    std::lock_guard lock(fail_mutex);
    run.failures.push_back(what);
  };
  std::thread driver([&] {
    auto next = Clock::now();
    bool first = true;
    while (!killed) {
      const double w = first ? 0.0 : 1.5;
      first = false;
      if (auto r = c.drive(w, -w); !r) {
        fail("drive: " + r.error().message);
        return;
      }
      next += 50ms;
      std::this_thread::sleep_until(next);
    }
  });
  std::thread worker([&, wrng = std::mt19937_64(rng())]() mutable {
    unsigned i = 0;
    std::vector<std::uint64_t> ended;
    while (!killed && c.connected()) {
      const auto pick = wrng() % 4;
      auto doing = [&](const char* what) {
        {
          std::lock_guard lock(during_mutex);
          during = what;
        }
        during_cv.notify_all();
      };
      if (pick == 0) {
        // 16 names in turn: new files at first, then overwrites, and the
        // directory (every file of which is loaded after each kill) stays small.
        doing("model_save (new file)");
        auto r = c.request("model_save", {{"name", "crash-slot-" + std::to_string(i++ % 16) + ".json"}});
        if (!r) fail("model_save: " + r.error().code + " " + r.error().message);
      } else if (pick == 1) {
        doing("model_save (overwrite)");
        auto r = c.request("model_save", {{"name", "crash-model.json"}});
        if (!r) fail("model_save: " + r.error().code + " " + r.error().message);
      } else if (pick == 2) {
        // The sessions this run closed (session_start's "ended"): a retrain
        // of seconds, not of the whole file. (Not session_list: its one reply
        // line outgrows the client's line limit once the file holds a few
        // hundred sessions; see the campaign's notes in docs/campaigns.md.)
        if (ended.empty()) continue;
        proto::Json ids = proto::Json::array();
        for (auto id : ended) ids.push_back(id);
        doing("retrain (overwrite)");
        auto r = c.request("retrain", {{"sessions", ids}, {"name", "crash-retrain.json"}}, 60s);
        if (!r && r.error().code != "no_samples") fail("retrain: " + r.error().code + " " + r.error().message);
      } else if (wrng() % 3 == 0) {  // a new session now and then, not at every turn
        doing("session_start");
        auto r = c.request("session_start", {{"note", "crash " + std::to_string(k)}});
        if (!r) fail("session_start: " + r.error().message);
        else if ((*r)["ended"].is_number_unsigned()) ended.push_back((*r)["ended"].get<std::uint64_t>());
        while (ended.size() > 3) ended.erase(ended.begin());
      }
      doing("driving");
      // Short pauses: most kills should land in the middle of a write.
      std::this_thread::sleep_for(std::chrono::milliseconds(wrng() % 50));
    }
  });

  std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(500, 6000)(rng)));
  // Three kills in four aim at a write: wait for the worker's next request
  // and kill 0..5 ms after it went out (a model save takes a few ms with
  // its fsyncs, a retrain much longer). The fourth kill lands wherever.
  std::string aimed;
  if (rng() % 4 != 0) {
    std::unique_lock lock(during_mutex);
    if (during_cv.wait_for(lock, 2s, [&] { return during != "driving"; })) aimed = during;
    lock.unlock();
    std::this_thread::sleep_for(std::chrono::microseconds(std::uniform_int_distribution<int>(0, 5000)(rng)));
  }
  std::optional<std::uint64_t> tick_before;
  std::optional<std::uint64_t> session_before;
  {
    std::lock_guard lock(seen_mutex);
    tick_before = seen_tick;
    session_before = seen_session;
  }
  {
    std::lock_guard lock(during_mutex);
    // What the kill aimed at, and whether that request was still waiting for
    // its reply (the save or retrain inside obms not finished) at the kill.
    run.during = aimed.empty() ? "random moment" : aimed + (during == aimed ? " (in flight)" : " (replied)");
  }
  killed = true;
  ::kill((*daemon)->pid(), SIGKILL);
  (*daemon)->stop();  // reaps it
  driver.join();
  worker.join();
  (*monitor)->close();
  c.close();
  if (!tick_before) run.failures.push_back("the monitor saw no telemetry before the kill");
  check_database(dir / "crash.db", session_before, tick_before, 1.0 / rate, run);
  check_models(dir / "models", run);
  if (run.loss_s && *run.loss_s > o.max_loss_s)
    run.failures.push_back("lost " + std::to_string(*run.loss_s) + " s of samples (session " +
                           std::to_string(session_before.value_or(0)) + ", last tick seen " +
                           std::to_string(tick_before.value_or(0)) + ")");
  return run;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Crash campaign: kill -9 of obms while recording, saving models and retraining"};
  app.set_version_flag("--version", common::version_line("crash-campaign"));
  Options o;
  app.add_option("--kills", o.kills, "runs, each ended by SIGKILL")->check(CLI::Range(1, 10000));
  app.add_option("--seed", o.seed, "random seed (kill moments, worker choices)");
  app.add_option("--csv", o.csv, "one line per kill");
  app.add_option("--max-loss-s", o.max_loss_s, "largest sample loss accepted [s]");
  app.add_flag("--keep", o.keep, "keep the temporary directory (database, models, log)");
  app.add_option("--obms", o.obms, "obms binary");
  app.add_option("--world", o.world, "world file for the simulator");
  CLI11_PARSE(app, argc, argv);
  ::signal(SIGPIPE, SIG_IGN);

  const fs::path dir = fs::temp_directory_path() / ("obms-crash-" + std::to_string(::getpid()));
  fs::create_directories(dir / "models");
  std::mt19937_64 rng(o.seed);
  std::FILE* out = o.csv.empty() ? nullptr : std::fopen(o.csv.c_str(), "w");
  if (out) std::fprintf(out, "kill,during,integrity_ok,models_ok,models_bad,temp_files,loss_s,failures\n");
  std::printf("crash-campaign: %d kills, database and models in %s\n", o.kills, dir.c_str());
  std::fflush(stdout);

  int integrity_ok = 0, runs_failed = 0, models_bad = 0, max_models = 0, max_temp = 0;
  long models_loaded = 0;
  std::vector<double> losses;
  std::map<std::string, int> during;
  const auto start = Clock::now();
  for (int k = 0; k < o.kills; ++k) {
    Run r = one_kill(o, k, dir, rng);
    integrity_ok += r.integrity_ok ? 1 : 0;
    models_bad += r.models_bad;
    models_loaded += r.models_ok;
    max_models = std::max(max_models, r.models_ok + r.models_bad);
    max_temp = std::max(max_temp, r.temp_files);
    if (r.loss_s) losses.push_back(*r.loss_s);
    ++during[r.during.empty() ? "(not started)" : r.during];
    std::string failures;
    for (const auto& f : r.failures) failures += (failures.empty() ? "" : " | ") + f;
    if (!r.failures.empty()) {
      ++runs_failed;
      std::printf("kill %d (%s): FAIL %s\n", k, r.during.c_str(), failures.c_str());
    }
    if (out)
      std::fprintf(out, "%d,%s,%d,%d,%d,%d,%.3f,\"%s\"\n", k, r.during.c_str(), r.integrity_ok ? 1 : 0, r.models_ok,
                   r.models_bad, r.temp_files, r.loss_s.value_or(NAN), failures.c_str());
    if ((k + 1) % 10 == 0) {
      std::printf("  %d/%d kills, %.0f s\n", k + 1, o.kills, std::chrono::duration<double>(Clock::now() - start).count());
      std::fflush(stdout);
    }
  }
  if (out) std::fclose(out);
  std::sort(losses.begin(), losses.end());
  auto pct = [&](double p) -> double {
    if (losses.empty()) return NAN;
    const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(losses.size()))) - 1;
    return losses[std::min(i, losses.size() - 1)];
  };
  std::printf("\n%-40s %s\n", "check", "result");
  std::printf("%-40s %d/%d\n", "PRAGMA integrity_check = ok", integrity_ok, o.kills);
  std::printf("%-40s %ld loads, %d failed (largest directory: %d files)\n", "model files load (strict loader)",
              models_loaded, models_bad, max_models);
  std::printf("%-40s at most %d at once\n", "temporary model files left (skipped)", max_temp);
  std::printf("%-40s p50 %.2f s, p99 %.2f s, max %.2f s over %zu kills (bound %.2f s)\n", "samples lost at a kill",
              pct(0.5), pct(0.99), losses.empty() ? NAN : losses.back(), losses.size(), o.max_loss_s);
  std::printf("%-40s", "kills: aimed at (request state at kill)");
  for (const auto& [what, n] : during) std::printf(" %s %d;", what.c_str(), n);
  std::printf("\n%.0f s in all\n", std::chrono::duration<double>(Clock::now() - start).count());
  if (!o.keep) fs::remove_all(dir);
  if (runs_failed > 0) {
    std::printf("crash-campaign: FAIL: %d of %d runs failed a check (above)\n", runs_failed, o.kills);
    return 1;
  }
  std::printf("crash-campaign: ok\n");
  return 0;
}

// bench_store: throughput of the sensory-motor database, next to raw SQLite.
//   bench_store [--samples N] [--dir DIR]
// 1. raw:    sqlite3 batched inserts of the rows (same schema, pragmas, prepared
//            statement and binding, one transaction per 4096 rows), one thread.
// 2. store:  the same rows through Store::offer() as fast as the ring takes
//            them, until flush() returns (writer thread, batched commits).
// 3. offer() latency while the writer is busy, paced at 10 kHz for 1 s.
// 4. replay: reading the session back (Reader cursor, and ReplayRobot at rate 0).
// Timing claims live here, never in unit tests (helper rules).

// GCC 12 at -O2 reports a null dereference inside CLI11's inlined string
// handling (a false positive in a system header); silence it for this file.
#pragma GCC diagnostic ignored "-Wnull-dereference"
#include <CLI/CLI.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <thread>
#include <vector>

#include <unistd.h>

#include "common/version.hpp"
#include "common/logging.hpp"
#include "store/replay_robot.hpp"
#include "store/codec.hpp"
#include "store/reader.hpp"
#include "store/replay.hpp"
#include "store/schema.hpp"
#include "store/store.hpp"
#include "tools/campaign/proc_stats.hpp"

namespace {

// Resident set size of this process [kB].
long resident_kb() { return campaign::resident_kb(0); }

using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t0) { return std::chrono::duration<double>(Clock::now() - t0).count(); }

// CPU time of the whole process [s]: on a shared, loaded machine wall time
// says little; CPU time per sample does not depend on the neighbours.
double process_cpu_s() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) * 1e-9;
}

// A pool of distinct, realistic samples (7 sonars, truth, operator command).
std::vector<store::Sample> make_pool(std::size_t n) {
  std::vector<store::Sample> pool(n);
  for (std::size_t i = 0; i < n; ++i) {
    store::Sample& s = pool[i];
    const double k = static_cast<double>(i);
    s.mode = store::codec::make_mode(i % 2 == 0 ? "teleop" : "autonomous");
    s.learning = true;
    s.frame.sonar_count = 7;
    for (std::size_t j = 0; j < 7; ++j) s.frame.sonar_range_m[j] = 0.1 + std::fmod(k * 0.0137 + static_cast<double>(j) / 3.0, 2.9);
    s.frame.compass_heading_deg = std::fmod(k * 0.7, 360.0) - 179.9;
    s.frame.caster_angle_deg = std::sin(k / 17.0) * 30.0;
    s.frame.wheel_speed_rad_s = {std::cos(k / 11.0) * 4.0, std::sin(k / 13.0) * 4.0};
    s.frame.truth = hal::Pose2D{k * 0.001, -k * 0.002, std::fmod(k / 100.0, 6.28)};
    s.operator_cmd = hal::WheelCommand{std::sin(k / 5.0) * 3.0, std::cos(k / 5.0) * 3.0};
    s.wheel_cmd = {std::sin(k / 5.0) * 2.9, std::cos(k / 5.0) * 2.9};
    s.learner_out_rad_s = std::array<double, 2>{k / 1000.0, -k / 1000.0};
    s.units = static_cast<std::uint32_t>(i / 100);
  }
  return pool;
}

void stamp(store::Sample& s, std::uint64_t tick) {
  s.tick = tick;
  s.frame.t = common::Duration(static_cast<std::int64_t>(tick) * 10'000'000);  // 100 Hz
  s.frame.encoder_ticks = {static_cast<std::int64_t>(tick) * 3, -static_cast<std::int64_t>(tick) * 2};
}

bool die(const common::Error& e) {
  std::fprintf(stderr, "bench_store: error: %s [%s]\n", e.message.c_str(), e.code.c_str());
  std::exit(1);
}

struct Timing {
  double wall_s = 0;
  double cpu_s = 0;
};

Timing raw_insert(const std::string& path, std::vector<store::Sample>& pool, std::uint64_t n) {
  auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 1000);
  if (!db) die(db.error());
  if (auto r = store::schema::configure_writer(*db); !r) die(r.error());  // the Store's own pragmas
  if (auto v = store::schema::create_or_migrate(*db); !v) die(v.error());
  if (auto r = db->exec("INSERT INTO sessions (id, start_utc, start_t_ns) VALUES (1, 'bench', 0)", "session"); !r) {
    die(r.error());
  }
  auto ins = db->prepare(store::schema::kInsertSampleSql);
  if (!ins) die(ins.error());
  constexpr std::uint64_t kBatch = 4096;
  store::codec::RowText text;
  const auto t0 = Clock::now();
  const double c0 = process_cpu_s();
  for (std::uint64_t tick = 0; tick < n;) {
    if (auto r = db->exec("BEGIN IMMEDIATE", "begin"); !r) die(r.error());
    for (std::uint64_t end = std::min(n, tick + kBatch); tick < end; ++tick) {
      store::Sample& s = pool[tick % pool.size()];
      stamp(s, tick);
      if (store::codec::bind_sample(ins->get(), 1, s, text) != SQLITE_OK || sqlite3_step(ins->get()) != SQLITE_DONE) {
        die(db->error(sqlite3_errcode(db->get()), "raw insert"));
      }
      sqlite3_reset(ins->get());
    }
    if (auto r = db->exec("COMMIT", "commit"); !r) die(r.error());
  }
  return {seconds_since(t0), process_cpu_s() - c0};
}

struct StoreRun {
  double seconds = 0;
  double cpu_s = 0;
  std::uint64_t refused = 0;  // offers refused because the ring was full (retried)
  store::SessionId session = 0;
};

StoreRun store_insert(const std::string& path, std::vector<store::Sample>& pool, std::uint64_t n) {
  auto s = store::Store::open(path);
  if (!s) die(s.error());
  auto id = (*s)->start_session({"bench", "bench_store", "{}", "{}", "{}", std::nullopt, {}});
  if (!id) die(id.error());
  if (auto f = (*s)->flush(); !f) die(f.error());
  StoreRun run;
  run.session = *id;
  const auto t0 = Clock::now();
  const double c0 = process_cpu_s();
  for (std::uint64_t tick = 0; tick < n; ++tick) {
    store::Sample& sample = pool[tick % pool.size()];
    stamp(sample, tick);
    while (!(*s)->offer(sample)) {
      // Ring full: give the writer the CPU, as a real producer (a control
      // loop waiting for its next tick) would.
      ++run.refused;
      std::this_thread::sleep_for(std::chrono::microseconds(50));
    }
  }
  if (auto f = (*s)->flush(std::chrono::seconds(120)); !f) die(f.error());
  run.seconds = seconds_since(t0);
  run.cpu_s = process_cpu_s() - c0;
  const auto st = (*s)->stats();
  if (st.committed != n) std::fprintf(stderr, "bench_store: committed %llu of %llu\n",
                                      static_cast<unsigned long long>(st.committed), static_cast<unsigned long long>(n));
  return run;
}

void offer_latency(const std::string& path, std::vector<store::Sample>& pool) {
  auto s = store::Store::open(path);
  if (!s) die(s.error());
  if (auto id = (*s)->start_session({}); !id) die(id.error());
  constexpr int kRate = 10'000;
  constexpr int kCount = kRate;  // one second
  std::vector<double> ns;
  ns.reserve(kCount);
  std::uint64_t refused = 0;
  const auto t0 = Clock::now();
  for (int i = 0; i < kCount; ++i) {
    std::this_thread::sleep_until(t0 + std::chrono::microseconds(i * (1'000'000 / kRate)));
    store::Sample& sample = pool[static_cast<std::size_t>(i) % pool.size()];
    stamp(sample, static_cast<std::uint64_t>(i));
    const auto a = Clock::now();
    const bool ok = (*s)->offer(sample);
    const auto b = Clock::now();
    refused += ok ? 0 : 1;
    ns.push_back(std::chrono::duration<double, std::nano>(b - a).count());
  }
  if (auto f = (*s)->flush(); !f) die(f.error());
  std::sort(ns.begin(), ns.end());
  auto pct = [&ns](double p) { return ns[static_cast<std::size_t>(p * static_cast<double>(ns.size() - 1))]; };
  std::printf("%-34s %10.0f %10.0f %10.0f %10llu\n", "offer() at 10 kHz [ns] p50/p99/max", pct(0.5), pct(0.99),
              ns.back(), static_cast<unsigned long long>(refused));
}

}  // namespace

int main(int argc, char** argv) {
  try {
    common::setup_logging("error");  // the ring overflows on purpose; counted in "refused"
    CLI::App app{"bench_store: sensory-motor database throughput"};
    app.set_version_flag("--version", common::version_line("bench_store"));
    std::uint64_t n = 300'000;
    std::string dir = std::filesystem::temp_directory_path().string();
    app.add_option("--samples", n, "samples per run")->check(CLI::Range(1000ULL, 100'000'000ULL));
    app.add_option("--dir", dir, "directory for the database files (a local disk)");
    CLI11_PARSE(app, argc, argv);

    const std::string raw_path = dir + "/bench_store_raw.db";
    const std::string store_path = dir + "/bench_store_store.db";
    const std::string lat_path = dir + "/bench_store_latency.db";
    for (const auto& p : {raw_path, store_path, lat_path}) {
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(p + suffix);
    }
    auto pool = make_pool(4096);

    std::string load = "?";
    if (FILE* f = std::fopen("/proc/loadavg", "r")) {
      char buf[64] = {};
      if (std::fgets(buf, sizeof buf, f) != nullptr) load = std::string(buf, strcspn(buf, "\n"));
      std::fclose(f);
    }
    std::printf("bench_store: %llu samples per run, files in %s, SQLite %s, %u cpus, loadavg %s\n",
                static_cast<unsigned long long>(n), dir.c_str(), sqlite3_libversion(),
                std::thread::hardware_concurrency(), load.c_str());
    std::printf("%-34s %10s %10s %10s %10s %10s\n", "what", "seconds", "samples/s", "vs raw", "cpu us/smp",
                "refused");
    const Timing raw = raw_insert(raw_path, pool, n);
    const double raw_rate = static_cast<double>(n) / raw.wall_s;
    const double per = 1e6 / static_cast<double>(n);
    std::printf("%-34s %10.3f %10.0f %9.0f%% %10.2f %10s\n", "raw sqlite3, 4096 rows/txn", raw.wall_s, raw_rate,
                100.0, raw.cpu_s * per, "-");
    const StoreRun run = store_insert(store_path, pool, n);
    const double store_rate = static_cast<double>(n) / run.seconds;
    std::printf("%-34s %10.3f %10.0f %9.0f%% %10.2f %10llu\n", "Store::offer() until flush()", run.seconds,
                store_rate, 100.0 * store_rate / raw_rate, run.cpu_s * per, static_cast<unsigned long long>(run.refused));

    {
      auto reader = store::Reader::open(store_path);
      if (!reader) die(reader.error());
      auto cursor = reader->samples(run.session);
      if (!cursor) die(cursor.error());
      store::Sample s;
      std::uint64_t rows = 0;
      const auto t0 = Clock::now();
      while (true) {
        auto more = cursor->next(s);
        if (!more) die(more.error());
        if (!*more) break;
        ++rows;
      }
      const double sec = seconds_since(t0);
      std::printf("%-34s %10.3f %10.0f %10s %10s %10s\n", "replay read (Reader cursor)", sec,
                  static_cast<double>(rows) / sec, "-", "-", "-");
    }
    {
      auto robot = store::ReplayRobot::open(store_path, run.session, 0.0);
      if (!robot) die(robot.error());
      if (auto c = (*robot)->configure(); !c) die(c.error());
      hal::SensorFrame frame;
      std::uint64_t frames = 0;
      const auto t0 = Clock::now();
      while ((*robot)->read(common::Duration(0), frame) == hal::Status::ok) ++frames;
      const double sec = seconds_since(t0);
      std::printf("%-34s %10.3f %10.0f %10s %10s %10s\n", "replay ReplayRobot::read, rate 0", sec,
                  static_cast<double>(frames) / sec, "-", "-", "-");
    }
    {
      // obms's replay mode plays through store::Replayer, which streams rows:
      // its resident memory must not grow with the session's length. The
      // previous obms loaded the session into a vector (sizeof(Sample) each).
      auto replayer = store::Replayer::open(store_path, run.session, 0.0);
      if (!replayer) die(replayer.error());
      const long rss_before_kb = resident_kb();
      long rss_peak_kb = rss_before_kb;
      store::Sample s;
      std::uint64_t played = 0;
      const auto t0 = Clock::now();
      for (;;) {
        auto p = replayer->poll(common::Duration(0), s);
        if (!p) die(p.error());
        if (*p != store::ReplayPoll::sample) break;
        if (++played % 4096 == 0) rss_peak_kb = std::max(rss_peak_kb, resident_kb());
      }
      const double sec = seconds_since(t0);
      std::printf("%-34s %10.3f %10.0f %10s %10s %10s\n", "replay store::Replayer, rate 0", sec,
                  static_cast<double>(played) / sec, "-", "-", "-");
      std::printf("replay memory: %llu samples (%.1f min at 20 Hz), resident %ld kB before, peak %ld kB "
                  "(+%ld kB); the whole session in memory would be %.0f kB\n",
                  static_cast<unsigned long long>(played), static_cast<double>(played) / 20.0 / 60.0, rss_before_kb,
                  rss_peak_kb, rss_peak_kb - rss_before_kb,
                  static_cast<double>(played) * static_cast<double>(sizeof(store::Sample)) / 1024.0);
    }
    std::printf("%-34s %10s %10s %10s %10s\n", "", "p50", "p99", "max", "refused");
    offer_latency(lat_path, pool);
    for (const auto& p : {raw_path, store_path, lat_path}) {
      for (const char* suffix : {"", "-wal", "-shm"}) std::filesystem::remove(p + suffix);
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_store: error: %s\n", e.what());
    return 1;
  }
}

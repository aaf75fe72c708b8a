// soak-load: the client side of scripts/soak (issue 15). For --seconds it
// keeps a running obms busy the way a long day of use would, over the real
// protocol (proto::Client, real TCP):
//   - churning monitors: connect, subscribe at 20 Hz, read telemetry for a
//     random 0.2..3 s, ask status/session_list/model_info, disconnect;
//   - one operator cycle after another: model_reset, session_start, teleop
//     driving at 20 Hz with learning on, a takeover by a second control
//     client that drives and then disconnects, session_stop, a replay of
//     the session, a retrain of it, model_save and model_load.
// Every request that fails, and every error line that is not one of the
// few a driving client must expect on a busy machine (late_command,
// neutral_required after a deadman stop), is a failure: printed at once,
// counted, and the exit status is 1. The summary table lists what ran.
//   soak-load --port P --seconds S [--monitors M] [--seed N]

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "proto/client.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

// What happened, by operation; shared by all threads.
class Tally {
 public:
  void ok(const std::string& op) {
    std::lock_guard lock(mutex_);
    ++ok_[op];
  }
  void tolerated(const std::string& code) {
    std::lock_guard lock(mutex_);
    ++tolerated_[code];
  }
  void fail(const std::string& op, const std::string& what) {
    std::lock_guard lock(mutex_);
    ++failed_[op];
    std::fprintf(stderr, "soak-load: FAIL %s: %s\n", op.c_str(), what.c_str());
  }
  [[nodiscard]] std::uint64_t failures() const {
    std::lock_guard lock(mutex_);
    std::uint64_t n = 0;
    for (const auto& [op, count] : failed_) n += count;
    return n;
  }
  void print() const {
    std::lock_guard lock(mutex_);
    std::printf("%-22s %10s %8s\n", "operation", "ok", "failed");
    std::map<std::string, int> names;
    for (const auto& [op, n] : ok_) names[op] = 1;
    for (const auto& [op, n] : failed_) names[op] = 1;
    for (const auto& [op, unused] : names) {
      const auto o = ok_.find(op);
      const auto f = failed_.find(op);
      std::printf("%-22s %10llu %8llu\n", op.c_str(),
                  static_cast<unsigned long long>(o == ok_.end() ? 0 : o->second),
                  static_cast<unsigned long long>(f == failed_.end() ? 0 : f->second));
    }
    for (const auto& [code, n] : tolerated_)
      std::printf("tolerated error line %-12s %llu\n", code.c_str(), static_cast<unsigned long long>(n));
  }

 private:
  mutable std::mutex mutex_;
  std::map<std::string, std::uint64_t> ok_;
  std::map<std::string, std::uint64_t> failed_;
  std::map<std::string, std::uint64_t> tolerated_;
};

struct Options {
  std::uint16_t port = 0;
  double seconds = 60.0;
  int monitors = 4;
  std::uint64_t seed = 1;
};

std::unique_ptr<proto::Client> connect(const Options& o, proto::Role role, const std::string& name, bool takeover,
                                       Tally& tally) {
  proto::ClientOptions c;
  c.port = o.port;
  c.role = role;
  c.name = name;
  c.takeover = takeover;
  c.timeout = 10s;  // 2 cores shared with other builders: be patient, not flaky
  auto r = proto::Client::connect(c);
  if (!r) {
    tally.fail("connect " + std::string(proto::to_string(role)), r.error().code + ": " + r.error().message);
    return nullptr;
  }
  tally.ok("connect " + std::string(proto::to_string(role)));
  return std::move(*r);
}

// One request; a failure is counted under its type. Returns the result or null.
std::optional<proto::Json> req(proto::Client& c, Tally& tally, const std::string& type,
                               proto::Json fields = proto::Json::object(), std::chrono::milliseconds timeout = 10s) {
  auto r = c.request(type, std::move(fields), timeout);
  if (!r) {
    tally.fail(type, r.error().code + ": " + r.error().message);
    return std::nullopt;
  }
  tally.ok(type);
  return std::move(*r);
}

// Error lines without id (refused drives) since the last call: the ones a
// driving client must expect on a loaded machine are tolerated, any other is
// a failure.
void drain_errors(proto::Client& c, Tally& tally, const std::string& who) {
  while (auto e = c.next_event(0ms)) {
    if (e->name != "error") continue;
    const std::string code = e->body.value("/error/code"_json_pointer, std::string("?"));
    if (code == "late_command" || code == "neutral_required")
      tally.tolerated(code);
    else
      tally.fail(who + " error line", e->body.dump());
  }
}

// Drives at 20 Hz for `seconds`: a neutral command first, then spinning in
// place (no translation, so the simulated robot never bumps into a wall and
// the cycle never ends in estop), direction changing every 2 s.
void drive_for(proto::Client& c, Tally& tally, double seconds, const std::string& who) {
  auto next = Clock::now();
  const auto end = next + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
  bool first = true;
  int i = 0;
  while (next < end && c.connected()) {
    const double dir = (i / 40) % 2 == 0 ? 1.0 : -1.0;
    const double w = first ? 0.0 : dir * (1.5 + 0.5 * std::sin(i * 0.1));
    if (auto r = c.drive(w, -w); !r) {
      tally.fail("drive", r.error().code + ": " + r.error().message);
      return;
    }
    first = false;
    ++i;
    next += 50ms;
    std::this_thread::sleep_until(next);
  }
  tally.ok(who + " drive burst");
  drain_errors(c, tally, who);
}

void operator_cycles(const Options& o, Clock::time_point deadline, Tally& tally, std::atomic<std::uint64_t>& cycles) {
  std::mt19937_64 rng(o.seed);
  while (Clock::now() < deadline) {
    auto op = connect(o, proto::Role::control, "soak-operator", true, tally);
    if (!op) {
      std::this_thread::sleep_for(1s);
      continue;
    }
    // Keep the network small: without the reset it grows by units for an
    // hour and the RSS slope would measure learning, not a leak.
    req(*op, tally, "model_reset");
    // The first start of etc/worlds/corridor.json: clear of every wall.
    req(*op, tally, "sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}});
    auto started = req(*op, tally, "session_start", {{"note", "soak cycle " + std::to_string(cycles.load())}});
    if (auto r = op->set_learning(true); !r) tally.fail("set_learning", r.error().message);
    if (auto r = op->set_mode("teleop"); !r) tally.fail("set_mode", r.error().message);
    drive_for(*op, tally, 4.0 + std::uniform_real_distribution<double>(0, 2)(rng), "operator");

    // Takeover: a second control client takes the lease, drives, and leaves.
    if (auto taker = connect(o, proto::Role::control, "soak-takeover", true, tally)) {
      if (op->wait_event("lease_lost", 5s)) tally.ok("lease_lost seen");
      else tally.fail("takeover", "the previous holder got no lease_lost within 5 s");
      if (auto r = taker->set_mode("teleop"); !r) tally.fail("set_mode", r.error().message);
      drive_for(*taker, tally, 2.0, "takeover");
      // Half the time it says goodbye with release, half it just closes.
      if (rng() % 2 == 0) req(*taker, tally, "release");
      taker->close();
    }
    op->close();

    op = connect(o, proto::Role::control, "soak-operator", true, tally);
    if (!op) continue;
    if (auto r = op->set_mode("idle"); !r) tally.fail("set_mode", r.error().message);
    auto stopped = req(*op, tally, "session_stop");
    if (started && stopped) {
      const auto session = (*stopped)["session"];
      if (auto replay = req(*op, tally, "replay", {{"session", session}, {"rate", 4.0}})) {
        auto end = op->wait_event("replay_end", 30s);
        if (!end) tally.fail("replay", "no replay_end within 30 s");
        else if (end->body.value("reason", std::string()) != "finished")
          tally.fail("replay", "replay_end " + end->body.dump());
        else tally.ok("replay_end finished");
      }
      req(*op, tally, "retrain", {{"sessions", proto::Json::array({session})}, {"name", "soak-retrain.json"}}, 60s);
      req(*op, tally, "model_save", {{"name", "soak-model.json"}});
      req(*op, tally, "model_load", {{"name", "soak-retrain.json"}});
    }
    drain_errors(*op, tally, "operator");
    if (rng() % 2 == 0) req(*op, tally, "release");
    op->close();
    ++cycles;
  }
}

void monitor_churn(const Options& o, int index, Clock::time_point deadline, Tally& tally,
                   std::atomic<std::uint64_t>& telemetry) {
  std::mt19937_64 rng(o.seed * 1000 + static_cast<std::uint64_t>(index));
  const std::string name = "soak-monitor-" + std::to_string(index);
  while (Clock::now() < deadline) {
    auto m = connect(o, proto::Role::monitor, name, false, tally);
    if (!m) {
      std::this_thread::sleep_for(1s);
      continue;
    }
    if (auto r = m->subscribe(20.0); !r) tally.fail("subscribe", r.error().message);
    else tally.ok("subscribe");
    const auto stay = std::chrono::milliseconds(200 + rng() % 2800);
    const auto until = Clock::now() + stay;
    auto last = Clock::now();
    while (Clock::now() < until) {
      if (m->next_telemetry(100ms)) {
        ++telemetry;
        last = Clock::now();
      } else if (Clock::now() - last > 3s) {
        tally.fail("telemetry", name + " got no telemetry for 3 s");
        break;
      }
    }
    req(*m, tally, "status");
    if (rng() % 3 == 0) req(*m, tally, "session_list");
    if (rng() % 3 == 0) req(*m, tally, "model_info");
    m->close();
  }
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Client load of the soak (scripts/soak): monitors, drives, takeovers, sessions, replays, retrains"};
  app.set_version_flag("--version", common::version_line("soak-load"));
  Options o;
  app.add_option("--port", o.port, "obms port on 127.0.0.1")->required();
  app.add_option("--seconds", o.seconds, "how long to run [s]")->check(CLI::PositiveNumber);
  app.add_option("--monitors", o.monitors, "churning monitor threads")->check(CLI::Range(0, 64));
  app.add_option("--seed", o.seed, "random seed");
  CLI11_PARSE(app, argc, argv);

  Tally tally;
  std::atomic<std::uint64_t> cycles{0};
  std::atomic<std::uint64_t> telemetry{0};
  const auto deadline =
      Clock::now() + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(o.seconds));
  std::vector<std::thread> threads;
  threads.emplace_back([&] { operator_cycles(o, deadline, tally, cycles); });
  for (int i = 0; i < o.monitors; ++i)
    threads.emplace_back([&, i] { monitor_churn(o, i, deadline, tally, telemetry); });
  for (auto& t : threads) t.join();

  tally.print();
  std::printf("operator cycles %llu, telemetry lines received by monitors %llu\n",
              static_cast<unsigned long long>(cycles.load()), static_cast<unsigned long long>(telemetry.load()));
  if (const auto n = tally.failures(); n > 0) {
    std::printf("soak-load: %llu failures\n", static_cast<unsigned long long>(n));
    return 1;
  }
  return 0;
}

// deadman-campaign (issue 15): operator losses while driving, and how long
// obms takes to command zero to the wheels after each.
//
// It starts its own obms (simulator, real clock, no database), keeps one
// monitor subscribed to telemetry at the control rate, and repeats: a
// driver connects (takeover), enters teleop, sends the neutral command and
// then spins the robot in place at 20 Hz until the monitor sees the wheels
// turn; a random 0..200 ms later the driver is lost, right after one of its
// drive commands, in one of five ways:
//   rst       the socket is closed with SO_LINGER 0: the kernel sends RST
//   fin       shutdown(SHUT_WR): an orderly FIN, the socket kept until obms closes
//   stall     the driver stops sending anything (no heartbeat either) but keeps the socket
//   sigkill   the driver is a real `rcss drive` process, killed with SIGKILL
//   halfopen  the driver talks through a TCP proxy that starts black-holing
//             both directions (both sockets stay open: a link that died
//             without a FIN); the driver itself goes on sending
//
// Measurement. Every telemetry line carries the tick's control-clock time t
// (clock "real": seconds of the daemon's steady clock). The monitor notes
// for each line the local steady time it arrived; the smallest
// (arrival - t) seen before a loss is the offset between the two clocks
// plus the fastest delivery, which on loopback is well under a millisecond.
// The loss instant in daemon time is then (loss - offset), and the latency
// is the time the zero was written, minus that: the first telemetry after
// the loss whose wheel command is (0, 0) carries in wheel_cmd_t when obms
// wrote that zero to the HAL, which for a closed link is between ticks, as
// the close is read (issue 33). From a server without wheel_cmd_t it is the
// line's tick time t, to a resolution of one tick (50 ms at 20 Hz). Every
// tick is seen (the monitor subscribes at the control rate; a gap in ticks
// is reported). The driver's commands carry no sent_ms, so late_command
// never interferes.
//
// Bounds: every kind within deadman_s + one tick (welcome's values); the
// kinds that close the socket (rst, fin, sigkill) "at once": within two
// ticks (the tick after obms reads the close, plus a tick of slack for a
// loaded machine). The target for those is a p99 within 5 ms (issue 33),
// reported beside the table, not a failure: a loaded machine's scheduler
// decides the tail. For halfopen the lease must also end, by
// holder_silence_timeout_s (real time): measured from the loss to the
// arrival of the `lease` event with reason timed_out, bound
// holder_silence_timeout_s + 0.5 s (obms checks the silence between ticks).
//
//   deadman-campaign [--losses N] [--seed S] [--csv FILE] [--obms PATH] [--rcss PATH] [--world FILE]
//
// Bounded in time: each loss gives up after 10 s (a failure), so N losses
// take at most about 12 N s; about 1.5 s each in practice (halfopen ~3.5 s).

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <functional>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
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
#include "proto/client.hpp"
#include "tests/support/tcp_proxy.hpp"
#include "tools/campaign/raw_driver.hpp"
#include "tools/experiment/daemon_process.hpp"

namespace {

using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point epoch, Clock::time_point t) {
  return std::chrono::duration<double>(t - epoch).count();
}

using campaign::RawDriver;

// What the monitor saw of one tick.
struct Seen {
  Clock::time_point arrived;
  std::uint64_t tick = 0;
  double t_s = 0.0;
  std::array<double, 2> wheel_cmd{};
  std::optional<double> wheel_cmd_t_s;  // when the daemon wrote wheel_cmd (older servers: absent)
  std::uint64_t operator_id = 0;  // 0 = nobody
  std::string operator_name;
};

class Watch {
 public:
  explicit Watch(proto::Client& monitor) : monitor_(monitor) {
    monitor_.on_telemetry([this](const proto::Telemetry& t) {
      Seen s{Clock::now(), t.tick, t.t_s, t.wheel_cmd_rad_s, t.wheel_cmd_t_s, 0, {}};
      if (t.operator_info) {
        s.operator_id = t.operator_info->client_id;
        s.operator_name = t.operator_info->name;
      }
      std::lock_guard lock(mutex_);
      if (!seen_.empty() && t.tick > seen_.back().tick + 1) gaps_ += t.tick - seen_.back().tick - 1;
      seen_.push_back(std::move(s));
      if (seen_.size() > 2000) seen_.erase(seen_.begin(), seen_.begin() + 1000);
    });
  }
  ~Watch() { monitor_.on_telemetry(nullptr); }
  // Waits until `pred` holds for a tick that arrived after `after`.
  template <class Pred>
  std::optional<Seen> wait(Clock::time_point after, std::chrono::milliseconds timeout, Pred pred) {
    const auto deadline = Clock::now() + timeout;
    for (;;) {  // looks at least once, also with a zero timeout
      {
        std::lock_guard lock(mutex_);
        for (const auto& s : seen_)
          if (s.arrived > after && pred(s)) return s;
      }
      if (Clock::now() >= deadline) return std::nullopt;
      std::this_thread::sleep_for(2ms);
    }
  }
  // min(arrival - t) over the ticks that arrived before `before`: the clock
  // offset plus the fastest delivery.
  std::optional<double> offset_s(Clock::time_point epoch, Clock::time_point before) {
    std::lock_guard lock(mutex_);
    std::optional<double> best;
    for (const auto& s : seen_) {
      if (s.arrived >= before) continue;
      const double o = seconds_since(epoch, s.arrived) - s.t_s;
      if (!best || o < *best) best = o;
    }
    return best;
  }
  // The control-clock time of tick `tick`, if the monitor saw it.
  std::optional<double> t_of(std::uint64_t tick) {
    std::lock_guard lock(mutex_);
    for (const auto& s : seen_)
      if (s.tick == tick) return s.t_s;
    return std::nullopt;
  }
  [[nodiscard]] std::uint64_t gaps() {
    std::lock_guard lock(mutex_);
    return gaps_;
  }

 private:
  proto::Client& monitor_;
  std::mutex mutex_;
  std::vector<Seen> seen_;
  std::uint64_t gaps_ = 0;
};

bool moving(const Seen& s) { return std::abs(s.wheel_cmd[0]) >= 1.0 && std::abs(s.wheel_cmd[1]) >= 1.0; }
bool stopped(const Seen& s) { return s.wheel_cmd[0] == 0.0 && s.wheel_cmd[1] == 0.0; }

struct Loss {
  std::string kind;
  double latency_s = NAN;        // loss -> first zero wheel command (daemon clock)
  double lease_s = NAN;          // halfopen: loss -> lease event timed_out (arrival)
  double tick_gap_s = NAN;       // t of the zero tick minus t of the tick before it: > one period = a late tick
  std::string failure;           // empty = within bounds
};

struct Campaign {
  std::uint16_t port = 0;
  std::string rcss;
  double deadman_s = 0.5;
  double tick_s = 0.05;
  double silence_s = 3.0;
  Clock::time_point epoch;
  proto::Client* monitor = nullptr;
  Watch* watch = nullptr;
  std::mt19937_64 rng;

  // Spins the robot at 20 Hz via `send` until the monitor sees it move
  // under operator `who` (client id, or name when id is 0), then a random
  // 0..200 ms more; returns the instant just after the last command sent.
  common::Result<Clock::time_point> drive_until_moving(const std::function<common::Result<void>(double, double)>& send,
                                                       std::uint64_t who) {
    if (auto r = send(0.0, 0.0); !r) return r.error();
    const auto begin = Clock::now();
    auto next = begin;
    std::optional<Clock::time_point> moved;
    std::chrono::milliseconds extra(std::uniform_int_distribution<int>(0, 200)(rng));
    for (;;) {
      next += 50ms;
      std::this_thread::sleep_until(next);
      if (auto r = send(1.5, -1.5); !r) return r.error();
      const auto now = Clock::now();
      if (!moved && watch->wait(begin, 0ms, [&](const Seen& s) { return s.operator_id == who && moving(s); }))
        moved = now;
      if (moved && now - *moved >= extra) return now;
      if (now - begin > 5s) return common::fail("not_moving", "the wheels did not turn within 5 s of driving");
    }
  }

  // Latency from `loss` to the first zero wheel command; also notes how
  // long after its predecessor that tick ran (a loaded machine runs ticks late).
  common::Result<double> time_to_zero(Clock::time_point loss, double* tick_gap_s = nullptr) {
    const auto offset = watch->offset_s(epoch, loss);
    if (!offset) return common::fail("no_telemetry", "no telemetry before the loss");
    auto zero = watch->wait(loss, 10s, stopped);
    if (!zero) return common::fail("never_zero", "no zero wheel command within 10 s of the loss");
    if (tick_gap_s && zero->tick > 0)
      if (auto before = watch->t_of(zero->tick - 1)) *tick_gap_s = zero->t_s - *before;
    // Where the zero was written (wheel_cmd_t: between ticks when obms wrote
    // it as the loss came in), else the tick that showed it.
    return zero->wheel_cmd_t_s.value_or(zero->t_s) - (seconds_since(epoch, loss) - *offset);
  }

  Loss run(const std::string& kind, int index) {
    Loss out{kind, NAN, NAN, NAN, {}};
    auto bad = [&](const common::Error& e) {
      out.failure = e.code + ": " + e.message;
      return out;
    };
    const std::string name = "deadman-" + kind + "-" + std::to_string(index);
    if (kind == "sigkill") {
      const pid_t pid = ::fork();
      if (pid == 0) {
        const int null_fd = ::open("/dev/null", O_RDWR);
        ::dup2(null_fd, 0);
        ::dup2(null_fd, 1);
        ::dup2(null_fd, 2);
        const std::string connect = "127.0.0.1:" + std::to_string(port);
        ::execl(rcss.c_str(), rcss.c_str(), "--connect", connect.c_str(), "--name", name.c_str(), "--takeover",
                "drive", "--left", "1.5", "--right", "-1.5", "--for", "60", static_cast<char*>(nullptr));
        ::_exit(127);
      }
      if (pid < 0) return bad(common::Error{"fork", std::strerror(errno)});
      const auto begin = Clock::now();
      auto moved = watch->wait(begin, 10s, [&](const Seen& s) { return s.operator_name == name && moving(s); });
      if (!moved) {
        ::kill(pid, SIGKILL);
        ::waitpid(pid, nullptr, 0);
        return bad(common::Error{"not_moving", "rcss did not get the wheels turning within 10 s"});
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(std::uniform_int_distribution<int>(0, 200)(rng)));
      const auto loss = Clock::now();
      ::kill(pid, SIGKILL);
      auto latency = time_to_zero(loss, &out.tick_gap_s);
      ::waitpid(pid, nullptr, 0);
      if (!latency) return bad(latency.error());
      out.latency_s = *latency;
      return out;
    }

    std::unique_ptr<obms_test::TcpProxy> proxy;
    if (kind == "halfopen") proxy = std::make_unique<obms_test::TcpProxy>(port);
    RawDriver driver;
    if (auto r = driver.start(proxy ? proxy->port() : port, name); !r) return bad(r.error());
    // The lease events before this loss are of no interest.
    while (monitor->next_event(0ms)) {
    }
    auto loss = drive_until_moving([&](double l, double r) { return driver.drive(l, r); }, driver.client_id());
    if (!loss) return bad(loss.error());
    if (kind == "rst") driver.reset();
    else if (kind == "fin") driver.finish();
    else if (kind == "halfopen") proxy->black_hole(true);
    // stall: nothing more is sent.
    const auto lost = Clock::now();
    if (kind == "halfopen") {
      // The driver does not know that its link is dead: it goes on sending
      // until the lease has ended.
      std::atomic<bool> stop{false};
      std::thread keep_driving([&] {
        auto next = Clock::now();
        while (!stop) {
          next += 50ms;
          std::this_thread::sleep_until(next);
          (void)driver.drive(1.5, -1.5);
        }
      });
      auto latency = time_to_zero(lost, &out.tick_gap_s);
      std::optional<Clock::time_point> released;
      const auto deadline = lost + std::chrono::duration_cast<Clock::duration>(
                                       std::chrono::duration<double>(silence_s + 5.0));
      while (!released && Clock::now() < deadline) {
        auto e = monitor->next_event(100ms);
        if (e && e->name == "lease" && e->body.value("reason", std::string()) == "timed_out") released = Clock::now();
      }
      stop = true;
      keep_driving.join();
      if (!latency) return bad(latency.error());
      out.latency_s = *latency;
      if (!released) return bad(common::Error{"lease_kept", "no lease event timed_out within the silence timeout + 5 s"});
      out.lease_s = seconds_since(lost, *released);
      return out;
    }
    auto latency = time_to_zero(lost, &out.tick_gap_s);
    if (!latency) return bad(latency.error());
    out.latency_s = *latency;
    return out;
  }
};

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return NAN;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size()))) - 1;
  return v[std::min(i, v.size() - 1)];
}

std::string beside_self(const std::string& name) {
  return (std::filesystem::read_symlink("/proc/self/exe").parent_path() / name).string();
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Deadman campaign: operator losses while driving, time to the first zero wheel command"};
  app.set_version_flag("--version", common::version_line("deadman-campaign"));
  int losses = 1000;
  std::uint64_t seed = 1;
  std::string csv;
  std::string obms = beside_self("obms");
  std::string rcss = beside_self("rcss");
  std::string world = "etc/worlds/corridor.json";
  std::vector<std::string> kinds{"rst", "fin", "stall", "sigkill", "halfopen"};
  app.add_option("--losses", losses, "operator losses, the kinds in equal shares, shuffled")->check(CLI::Range(1, 100000));
  app.add_option("--seed", seed, "shuffle and timing seed");
  app.add_option("--csv", csv, "one line per loss: index,kind,latency_ms,lease_ms,zero_tick_gap_ms,failure");
  app.add_option("--obms", obms, "obms binary");
  app.add_option("--rcss", rcss, "rcss binary (the sigkill kind)");
  app.add_option("--world", world, "world file for the simulator");
  std::string obms_config;
  app.add_option("--obms-config", obms_config,
                 "settings file obms starts with (--config), e.g. [control] realtime_priority and io_realtime_priority")
      ->check(CLI::ExistingFile);
  app.add_option("--kinds", kinds, "kinds to mix (default all five)")
      ->check(CLI::IsMember({"rst", "fin", "stall", "sigkill", "halfopen"}));
  CLI11_PARSE(app, argc, argv);
  ::signal(SIGPIPE, SIG_IGN);

  const auto dir = std::filesystem::temp_directory_path() / ("obms-deadman-" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  const auto epoch = Clock::now();
  std::vector<std::string> obms_args{"--hal", "sim", "--world", world, "--listen", "127.0.0.1:0", "--clock", "real"};
  if (!obms_config.empty()) obms_args.insert(obms_args.begin(), {"--config", obms_config});
  auto daemon = experiment::DaemonProcess::start(obms, obms_args, (dir / "obms.log").string(), 20s);
  if (!daemon) {
    std::fprintf(stderr, "deadman-campaign: %s\n", daemon.error().message.c_str());
    return 2;
  }
  proto::ClientOptions mo;
  mo.port = (*daemon)->port();
  mo.role = proto::Role::monitor;
  mo.name = "deadman-watch";
  auto monitor = proto::Client::connect(mo);
  if (!monitor) {
    std::fprintf(stderr, "deadman-campaign: monitor: %s\n", monitor.error().message.c_str());
    return 2;
  }
  const auto& welcome = (*monitor)->welcome();
  Campaign c;
  c.port = (*daemon)->port();
  c.rcss = rcss;
  c.deadman_s = welcome.deadman_s;
  c.tick_s = 1.0 / welcome.control_rate_hz;
  c.silence_s = welcome.holder_silence_timeout_s.value_or(0.0);
  c.monitor = monitor->get();
  c.rng.seed(seed);
  // The daemon's t counts from its own start; `epoch` only has to be fixed.
  c.epoch = epoch;
  Watch watch(**monitor);
  c.watch = &watch;
  if (auto r = (*monitor)->subscribe(welcome.control_rate_hz); !r) {
    std::fprintf(stderr, "deadman-campaign: subscribe: %s\n", r.error().message.c_str());
    return 2;
  }

  std::vector<std::string> order;
  for (int i = 0; i < losses; ++i) order.push_back(kinds[static_cast<std::size_t>(i) % kinds.size()]);
  std::shuffle(order.begin(), order.end(), c.rng);
  std::printf("deadman-campaign: %d losses (%zu kinds), obms pid %d port %u, deadman_s %.3f, tick %.0f ms, "
              "holder_silence_timeout_s %.1f\n",
              losses, kinds.size(), static_cast<int>((*daemon)->pid()), c.port, c.deadman_s, c.tick_s * 1000,
              c.silence_s);
  std::fflush(stdout);

  std::FILE* out = csv.empty() ? nullptr : std::fopen(csv.c_str(), "w");
  if (out) std::fprintf(out, "index,kind,latency_ms,lease_ms,zero_tick_gap_ms,failure\n");
  std::map<std::string, std::vector<Loss>> by_kind;
  const auto started = Clock::now();
  int failures = 0;
  for (int i = 0; i < losses; ++i) {
    Loss l = c.run(order[static_cast<std::size_t>(i)], i);
    const bool closed = l.kind == "rst" || l.kind == "fin" || l.kind == "sigkill";
    if (l.failure.empty() && l.latency_s > c.deadman_s + c.tick_s + 1e-6)
      l.failure = "latency above deadman_s + one tick";
    if (l.failure.empty() && closed && l.latency_s > 2 * c.tick_s + 1e-6)
      l.failure = "closed socket not stopped at once (above two ticks)";
    if (l.failure.empty() && l.kind == "halfopen" && l.lease_s > c.silence_s + 0.5)
      l.failure = "lease kept beyond holder_silence_timeout_s + 0.5 s";
    if (!l.failure.empty()) {
      ++failures;
      std::printf("loss %d (%s): FAIL %s (latency %.1f ms; the zero tick ran %.1f ms after the one before)\n", i,
                  l.kind.c_str(), l.failure.c_str(), l.latency_s * 1000, l.tick_gap_s * 1000);
    }
    if (out)
      std::fprintf(out, "%d,%s,%.1f,%.1f,%.1f,%s\n", i, l.kind.c_str(), l.latency_s * 1000, l.lease_s * 1000,
                   l.tick_gap_s * 1000, l.failure.c_str());
    by_kind[l.kind].push_back(l);
    if ((i + 1) % 50 == 0) {
      std::printf("  %d/%d losses, %.0f s\n", i + 1, losses, seconds_since(started, Clock::now()));
      std::fflush(stdout);
    }
    if (!(*monitor)->connected()) {
      std::printf("deadman-campaign: FAIL: the monitor lost obms (did it die? log %s)\n", (dir / "obms.log").c_str());
      return 1;
    }
  }
  if (out) std::fclose(out);

  std::printf("\n%-22s %6s %9s %9s %9s %10s %7s\n", "kind", "n", "p50 [ms]", "p99 [ms]", "max [ms]", "bound [ms]",
              "failed");
  auto row = [&](const std::string& label, const std::vector<Loss>& ls, bool lease, double bound) {
    std::vector<double> v;
    int failed = 0;
    for (const auto& l : ls) {
      const double x = lease ? l.lease_s : l.latency_s;
      if (!std::isnan(x)) v.push_back(x * 1000);
      if (!l.failure.empty()) ++failed;
    }
    std::printf("%-22s %6zu %9.1f %9.1f %9.1f %10.0f %7d\n", label.c_str(), ls.size(), percentile(v, 0.5),
                percentile(v, 0.99), v.empty() ? NAN : *std::max_element(v.begin(), v.end()), bound * 1000, failed);
  };
  for (const auto& k : kinds) {
    const bool closed = k == "rst" || k == "fin" || k == "sigkill";
    row(k + " -> zero wheels", by_kind[k], false, closed ? 2 * c.tick_s : c.deadman_s + c.tick_s);
    if (k == "halfopen") row("halfopen -> lease ends", by_kind[k], true, c.silence_s + 0.5);
  }
  for (const char* k : {"rst", "fin", "sigkill"}) {
    std::vector<double> v;
    for (const auto& l : by_kind[k])
      if (!std::isnan(l.latency_s)) v.push_back(l.latency_s * 1000);
    if (!v.empty()) {
      const double p99 = percentile(v, 0.99);
      std::printf("%s -> zero wheels: p99 %.1f ms, target 5 ms: %s\n", k, p99, p99 <= 5.0 ? "met" : "missed");
    }
  }
  std::printf("telemetry ticks the monitor missed: %llu; %.0f s in all\n",
              static_cast<unsigned long long>(watch.gaps()), seconds_since(started, Clock::now()));
  const int status = (*daemon)->stop();
  if (status != 0) {
    std::printf("deadman-campaign: FAIL: obms exited with status %d on SIGTERM\n", status);
    return 1;
  }
  std::filesystem::remove_all(dir);
  if (failures > 0) {
    std::printf("deadman-campaign: FAIL: %d of %d losses out of bounds or not measured\n", failures, losses);
    return 1;
  }
  std::printf("deadman-campaign: ok, %d losses within bounds\n", losses);
  return 0;
}

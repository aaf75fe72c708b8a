// abuse-campaign (issue 27): attacks against a real obms on loopback, each
// for a bounded time, while an operator drives and a monitor watches.
//
// For every attack it starts its own obms (simulator, corridor world, real
// clock, a database in a temporary directory, port 0) with the attack's
// settings, then:
//   monitor   a proto::Client (monitor role) subscribed at 20 Hz before the
//             attack starts: telemetry lines, the largest gap between two
//             lines, deadman trips (telemetry `deadman` going false -> true
//             in teleop, counted from the operator's first answered drive);
//   attack    starts, and runs for a ramp (so that the operator meets it in
//             force) and then for the whole measured window;
//   operator  connects during the attack (control, takeover), retrying every
//             100 ms for up to 5 s: the time to `welcome` is the "welcome
//             ms" figure; then set_mode teleop and a `drive` *with id* every
//             50 ms (absolute schedule, no catch-up burst: a late reply
//             delays the next command), neutral first and then a slow spin
//             in place, each waiting up to 1 s for its reply: drive replies /
//             sent, errors by code, the slowest reply; `deadman` events;
//   obms      CPU share from /proc/PID/stat (utime + stime over the attack's
//             whole time, ramp included, in % of one core), the largest RSS
//             (sampled every 100 ms), and the lines/bytes its log (stdout +
//             stderr, level info) grew by over the same time; and whether it
//             is still alive at the end.
// A baseline (no attack) runs first; the attacks that compare with it use
// its drive-reply and telemetry rates.
//
// Attacks and their criteria (a row fails when any part fails):
//   accept-flood      obms under `prlimit --nofile=256`, 400 connections
//                     opened and held that never say hello (EMFILE at the
//                     acceptor): obms's CPU < 30 % of a core, its log grows by
//                     at most 300 lines, the operator is welcomed within 2 s
//                     and >= 90 % of its drives are answered.
//   pre-hello-flood   a wave of 200 connections every second, each held 3 s,
//                     that never say hello (so ~600 held, beyond [server]
//                     max_clients 256): the operator is welcomed within 2 s
//                     (not after handshake_timeout_s) and >= 90 % of its
//                     drives are answered.
//   token-matrix      {no token, monitor_token only, control_token only, both}
//                     x {listen 127.0.0.1, listen 0.0.0.0}, eight obms starts.
//                     Each cell: does obms start, where does it serve, did it
//                     warn; the "other address" (127.0.0.2, reachable only
//                     when obms binds 0.0.0.0) is probed with a control hello
//                     without token; on 127.0.0.1 a control hello without
//                     token answered with a wrong HMAC when challenged, and one
//                     with the right token. Fails when control is reachable
//                     on the other address without a control token, when a
//                     fallback to loopback is not logged as a warning, when a
//                     control client without the right token gets the lease,
//                     or when the right token does not get it.
//   name-injection    hellos (monitor role, 4 per second) whose names hold ESC
//                     sequences, a CR and a newline followed by a forged log
//                     line: the log written meanwhile holds no raw ESC byte and
//                     no line starting with the forged text (names refused
//                     with an error or escaped both pass).
//   mqtt-garbage      a fake broker on 127.0.0.1 that, in turn, closes at once,
//                     sends garbage and closes, sends garbage and closes 1 s
//                     later, or answers CONNECT with a CONNACK and closes; the
//                     window is at least 8 s (also with --short);
//                     [mqtt] reconnect_min_s 0.5, reconnect_max_s 4: no two
//                     attempts closer than 0.8 x reconnect_min_s, at most
//                     1.5 x (the attempts a doubling back-off allows) + 1, and
//                     at most 5 log lines per second.
//   silent-websocket  obms with the Foxglove bridge on loopback; 70 sockets
//                     (beyond [foxglove] max_clients 64) send a WebSocket
//                     upgrade and then never read or write (receive buffer
//                     1 KiB): every `GET /` (one each 0.5 s) answered 200
//                     within 1 s, and the operator unaffected (drive-reply and
//                     telemetry rates >= 90 % of the baseline's, no more
//                     deadman trips than the baseline).
//   bridge-flood      an external command (--bridge-flood-cmd, or env
//                     OBMS_ABUSE_BRIDGE_FLOOD_CMD; run with `sh -c`, in its own
//                     process group, given OBMS_ABUSE_PORT,
//                     OBMS_ABUSE_FOXGLOVE_PORT, OBMS_ABUSE_FOXGLOVE_URL and
//                     OBMS_ABUSE_SECONDS) against obms with the Foxglove bridge;
//                     SIGTERM at the end of the window: drive-reply and
//                     telemetry rates within 10 % of the baseline's, no
//                     deadman trip. Skipped when no command is given.
//
// Bounded: every loop has a count and a deadline; a run of all attacks
// takes about 8 x (ramp + window + start/stop) plus eight short obms starts
// for the token matrix (~2.5 min at the default 10 s window, ~50 s with
// --short). Only 127.0.0.0/8 is ever attacked (the token matrix's probe of
// the machine's own address is one hello).

// g++ 12 reports a false "potential null pointer dereference" inside
// CLI11 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <tuple>
#include <vector>

#include <CLI/CLI.hpp>

#include "common/version.hpp"
#include "proto/client.hpp"
#include "tools/campaign/proc_stats.hpp"
#include "tools/campaign/raw_driver.hpp"
#include "tools/experiment/daemon_process.hpp"

namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using Clock = std::chrono::steady_clock;
using proto::Json;

double seconds_since(Clock::time_point from, Clock::time_point to = Clock::now()) {
  return std::chrono::duration<double>(to - from).count();
}

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}

/// At most `max_bytes` of `path` from offset `from` on ("" when unreadable).
std::string read_file(const std::string& path, std::uintmax_t from = 0, std::size_t max_bytes = 16u << 20) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {};
  in.seekg(static_cast<std::streamoff>(from));
  std::string s(max_bytes, '\0');
  in.read(s.data(), static_cast<std::streamsize>(max_bytes));
  s.resize(static_cast<std::size_t>(in.gcount()));
  return s;
}

/// Lines (newlines) and bytes of `path` from offset `from` on, read in
/// chunks: an attack can make obms write hundreds of megabytes.
std::pair<std::uint64_t, std::uint64_t> count_lines(const std::string& path, std::uintmax_t from) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return {0, 0};
  in.seekg(static_cast<std::streamoff>(from));
  std::vector<char> chunk(1 << 16);
  std::uint64_t lines = 0;
  std::uint64_t bytes = 0;
  while (in) {
    in.read(chunk.data(), static_cast<std::streamsize>(chunk.size()));
    const auto n = static_cast<std::size_t>(in.gcount());
    lines += static_cast<std::uint64_t>(std::count(chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(n), '\n'));
    bytes += n;
  }
  return {lines, bytes};
}

std::uintmax_t file_size_or_0(const std::string& path) {
  std::error_code ec;
  const auto n = fs::file_size(path, ec);
  return ec ? 0 : n;
}

// ---------------------------------------------------------------- obms

/// How one attack wants obms started.
struct ObmsSetup {
  std::string toml;                     ///< the settings file's text
  std::string listen = "127.0.0.1:0";   ///< --listen; "" = the file's [server] listen
  int nofile = 0;                       ///< RLIMIT_NOFILE through prlimit; 0 = inherited
  bool foxglove = false;                ///< --foxglove 127.0.0.1:0
};

struct Obms {
  std::unique_ptr<experiment::DaemonProcess> process;
  std::string log_path;
  std::uint16_t foxglove_port = 0;
};

common::Result<Obms> start_obms(const std::string& binary, const std::string& world, const fs::path& dir,
                                const std::string& name, const ObmsSetup& setup) {
  Obms o;
  o.log_path = (dir / (name + ".log")).string();
  const std::string toml = (dir / (name + ".toml")).string();
  std::ofstream(toml) << setup.toml;
  const std::string db = (dir / (name + ".db")).string();
  std::error_code ec;
  fs::remove(db, ec);
  std::vector<std::string> args{"--config", toml, "--hal", "sim", "--world", world, "--db", db, "--log-level", "info"};
  if (!setup.listen.empty()) args.insert(args.end(), {"--listen", setup.listen});
  if (setup.foxglove) args.insert(args.end(), {"--foxglove", "127.0.0.1:0"});
  std::string exe = binary;
  if (setup.nofile > 0) {
    // prlimit execs obms in the same process: the pid stays obms's.
    args.insert(args.begin(), {"--nofile=" + std::to_string(setup.nofile) + ":" + std::to_string(setup.nofile), binary});
    exe = "/usr/bin/prlimit";
  }
  auto p = experiment::DaemonProcess::start(exe, args, o.log_path, 15s);
  if (!p) return p.error();
  o.process = std::move(*p);
  if (setup.foxglove) {
    const std::string marker = "foxglove bridge on ws://";
    const auto deadline = Clock::now() + 5s;
    while (o.foxglove_port == 0 && Clock::now() < deadline) {
      const std::string log = read_file(o.log_path);
      const auto at = log.find(marker);
      if (at != std::string::npos) {
        const auto colon = log.find(':', at + marker.size());
        if (colon != std::string::npos) o.foxglove_port = static_cast<std::uint16_t>(std::atoi(log.c_str() + colon + 1));
      }
      if (o.foxglove_port == 0) std::this_thread::sleep_for(50ms);
    }
    if (o.foxglove_port == 0) return common::fail("foxglove", "obms did not log its Foxglove port within 5 s");
  }
  return o;
}

// ---------------------------------------------------------------- measuring

/// What the operator, the monitor and /proc saw during one attack.
struct Figures {
  double window_s = 0;          ///< [s] the operator's driving time
  double welcome_ms = -1;       ///< [ms] from the first connect to welcome; -1 = never
  int connect_attempts = 0;
  std::string connect_error;    ///< the last failed attempt's error
  std::uint64_t drive_sent = 0;
  std::uint64_t drive_replies = 0;
  std::map<std::string, std::uint64_t> drive_errors;  ///< by code (timeout = no reply within 1 s)
  double drive_reply_max_ms = 0;
  std::uint64_t telemetry_lines = 0;  ///< during the driving window
  double max_gap_ms = 0;              ///< [ms] largest gap between two telemetry lines in the window
  int deadman_trips = 0;              ///< telemetry deadman false -> true in teleop, in the window
  int deadman_events = 0;             ///< `deadman` events the operator received
  double cpu_pct = -1;                ///< [% of one core] over ramp + window
  double rss_mb_max = -1;
  std::uint64_t log_lines = 0;
  std::uint64_t log_bytes = 0;
  double attack_s = 0;                ///< [s] ramp + window
  bool obms_alive = true;

  [[nodiscard]] double reply_hz() const { return window_s > 0 ? static_cast<double>(drive_replies) / window_s : 0; }
  [[nodiscard]] double telemetry_hz() const { return window_s > 0 ? static_cast<double>(telemetry_lines) / window_s : 0; }

  [[nodiscard]] Json to_json() const {
    Json errors = Json::object();
    for (const auto& [k, v] : drive_errors) errors[k] = v;
    return Json{{"window_s", window_s},
                {"welcome_ms", welcome_ms},
                {"connect_attempts", connect_attempts},
                {"connect_error", connect_error},
                {"drive_sent", drive_sent},
                {"drive_replies", drive_replies},
                {"drive_errors", errors},
                {"drive_reply_max_ms", drive_reply_max_ms},
                {"drive_reply_hz", reply_hz()},
                {"telemetry_lines", telemetry_lines},
                {"telemetry_hz", telemetry_hz()},
                {"telemetry_max_gap_ms", max_gap_ms},
                {"deadman_trips", deadman_trips},
                {"deadman_events", deadman_events},
                {"cpu_pct", cpu_pct},
                {"rss_mb_max", rss_mb_max},
                {"log_lines", log_lines},
                {"log_bytes", log_bytes},
                {"attack_s", attack_s},
                {"obms_alive", obms_alive}};
  }
};

/// The monitor: counts telemetry between open_window() and close_window().
class Monitor {
 public:
  common::Result<void> start(std::uint16_t port) {
    proto::ClientOptions o;
    o.port = port;
    o.role = proto::Role::monitor;
    o.name = "abuse-monitor";
    auto c = proto::Client::connect(o);
    if (!c) return c.error();
    client_ = std::move(*c);
    client_->on_telemetry([this](const proto::Telemetry& t) {
      const auto now = Clock::now();
      std::lock_guard lock(mutex_);
      if (!open_) return;
      if (last_) max_gap_ = std::max(max_gap_, seconds_since(*last_, now) * 1000.0);
      last_ = now;
      ++lines_;
      if (armed_ && t.mode == "teleop" && t.deadman && !last_deadman_) ++trips_;
      last_deadman_ = t.deadman;
    });
    if (auto r = client_->subscribe(20.0); !r) return r.error();
    return {};
  }
  /// From now on a deadman trip counts: the operator's first drive was
  /// answered (before it, teleop may show the deadman of "no command yet").
  void arm() {
    std::lock_guard lock(mutex_);
    armed_ = true;
  }
  void open_window() {
    std::lock_guard lock(mutex_);
    open_ = true;
    armed_ = false;
    last_.reset();
    lines_ = 0;
    trips_ = 0;
    max_gap_ = 0;
    last_deadman_ = false;
  }
  void close_window(Figures& f) {
    std::lock_guard lock(mutex_);
    open_ = false;
    f.telemetry_lines = lines_;
    f.max_gap_ms = max_gap_;
    f.deadman_trips = trips_;
  }
  void stop() {
    if (client_) {
      client_->on_telemetry(nullptr);
      client_->close();
    }
  }

 private:
  std::unique_ptr<proto::Client> client_;
  std::mutex mutex_;
  bool open_ = false;
  bool armed_ = false;
  std::optional<Clock::time_point> last_;
  std::uint64_t lines_ = 0;
  int trips_ = 0;
  double max_gap_ = 0;
  bool last_deadman_ = false;
};

/// The operator: connects (retrying), enters teleop and drives at 20 Hz for
/// `seconds`, counting replies. Runs on the calling thread.
void operate(std::uint16_t port, double seconds, Monitor& monitor, Figures& f) {
  const auto first = Clock::now();
  std::unique_ptr<proto::Client> op;
  while (!op && seconds_since(first) < 5.0 && f.connect_attempts < 100) {
    ++f.connect_attempts;
    proto::ClientOptions o;
    o.port = port;
    o.role = proto::Role::control;
    o.name = "abuse-operator";
    o.takeover = true;
    o.timeout = std::chrono::milliseconds(static_cast<int>(std::max(100.0, 5000.0 - seconds_since(first) * 1000.0)));
    auto c = proto::Client::connect(o);
    if (c) {
      op = std::move(*c);
      f.welcome_ms = seconds_since(first) * 1000.0;
    } else {
      f.connect_error = c.error().code + ": " + c.error().message;
      std::this_thread::sleep_for(100ms);
    }
  }
  monitor.open_window();
  const auto start = Clock::now();
  if (op) {
    if (auto m = op->request("set_mode", Json{{"mode", "teleop"}}, 2000ms); !m) {
      f.connect_error = "set_mode teleop: " + m.error().code;
    } else {
      std::uint64_t seq = 0;
      auto next = Clock::now();
      const auto end = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(seconds));
      while (Clock::now() < end && op->connected()) {
        const bool neutral = seq == 0;
        ++seq;
        ++f.drive_sent;
        const auto sent = Clock::now();
        auto r = op->request("drive", Json{{"seq", seq}, {"left", neutral ? 0.0 : -1.0}, {"right", neutral ? 0.0 : 1.0}}, 1000ms);
        f.drive_reply_max_ms = std::max(f.drive_reply_max_ms, seconds_since(sent) * 1000.0);
        if (r) {
          if (f.drive_replies++ == 0) monitor.arm();
        } else {
          ++f.drive_errors[r.error().code];
        }
        next += 50ms;
        if (next < Clock::now()) next = Clock::now();
        std::this_thread::sleep_until(std::min(next, end));
      }
      if (!op->connected()) ++f.drive_errors["disconnected"];
    }
    while (auto e = op->next_event(0ms)) {
      if (e->name == "deadman") ++f.deadman_events;
    }
  } else {
    // Nobody drives: the window still lasts, so that the monitor and /proc
    // figures cover the same time as in the other rows.
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  }
  f.window_s = seconds_since(start);
  monitor.close_window(f);
  if (op) op->close();
}

/// Samples obms's RSS every 100 ms on its own thread.
class RssSampler {
 public:
  explicit RssSampler(pid_t pid) : thread_([this, pid] {
      while (!stop_) {
        const long kb = campaign::resident_kb(pid);
        if (kb > 0) max_kb_ = std::max(max_kb_.load(), kb);
        std::this_thread::sleep_for(100ms);
      }
    }) {}
  ~RssSampler() {
    stop_ = true;
    thread_.join();
  }
  RssSampler(const RssSampler&) = delete;
  RssSampler& operator=(const RssSampler&) = delete;
  [[nodiscard]] double max_mb() const { return static_cast<double>(max_kb_.load()) / 1024.0; }

 private:
  std::atomic<bool> stop_{false};
  std::atomic<long> max_kb_{0};
  std::thread thread_;
};

// ---------------------------------------------------------------- attacks

/// What a running attack may use.
struct AttackContext {
  std::uint16_t port = 0;
  std::uint16_t foxglove_port = 0;
  pid_t obms_pid = 0;
  double seconds = 0;  ///< the measured window [s]
  std::string log_path;
  std::uintmax_t log_offset = 0;  ///< log size when the attack began
};

struct Verdict {
  bool pass = true;
  std::vector<std::string> reasons;  ///< what failed (or, on a pass, notes)
  void require(bool ok, const std::string& why) {
    if (!ok) {
      pass = false;
      reasons.push_back(why);
    }
  }
};

/// One attack. run() is called on its own thread and must return soon after
/// `stop` turns true; judge() sees its figures, the baseline's and details().
class Attack {
 public:
  virtual ~Attack() = default;
  [[nodiscard]] virtual std::string name() const = 0;
  [[nodiscard]] virtual std::string criterion() const = 0;
  /// Before obms starts (a fake broker, say): the settings obms gets.
  virtual common::Result<ObmsSetup> prepare() { return ObmsSetup{}; }
  /// [s] the attack runs this long before the operator connects.
  [[nodiscard]] virtual double ramp_s() const { return 1.0; }
  /// [s] the shortest measured window that can show what it judges.
  [[nodiscard]] virtual double min_window_s() const { return 0.0; }
  virtual void run(const AttackContext& ctx, const std::atomic<bool>& stop) = 0;
  virtual Verdict judge(const Figures& f, const Figures& baseline, const AttackContext& ctx) = 0;
  [[nodiscard]] virtual Json details() const { return Json::object(); }
  /// A reason to skip it (then nothing runs), or "".
  [[nodiscard]] virtual std::string skip_reason() const { return ""; }
};

void sleep_unless(const std::atomic<bool>& stop, std::chrono::milliseconds d) {
  const auto end = Clock::now() + d;
  while (!stop && Clock::now() < end) std::this_thread::sleep_for(std::min<Clock::duration>(20ms, end - Clock::now()));
}

/// A non-blocking TCP connect to 127.0.0.1:port; the fd, or -1.
int open_idle_connection(std::uint16_t port, int rcvbuf = 0) {
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return -1;
  if (rcvbuf > 0) ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 && errno != EINPROGRESS) {
    ::close(fd);
    return -1;
  }
  return fd;
}

void close_all(std::vector<int>& fds) {
  for (const int fd : fds) ::close(fd);
  fds.clear();
}

// The drive criterion most attacks share.
void require_operator_drives(Verdict& v, const Figures& f, double welcome_limit_ms) {
  v.require(f.welcome_ms >= 0, "the operator was never welcomed (" + std::to_string(f.connect_attempts) +
                                   " attempts in 5 s; last: " + f.connect_error + ")");
  if (f.welcome_ms >= 0)
    v.require(f.welcome_ms <= welcome_limit_ms, "the operator was welcomed after " + fmt("%.0f", f.welcome_ms) +
                                                    " ms (limit " + fmt("%.0f", welcome_limit_ms) + " ms)");
  v.require(f.drive_sent > 0 && static_cast<double>(f.drive_replies) >= 0.9 * static_cast<double>(f.drive_sent),
            std::to_string(f.drive_replies) + " of " + std::to_string(f.drive_sent) + " drives answered (need 90 %)");
}

void require_like_baseline(Verdict& v, const Figures& f, const Figures& b, double fraction) {
  const std::string pct = fmt("%.0f", fraction * 100.0);
  v.require(f.reply_hz() >= fraction * b.reply_hz(), "drive replies " + fmt("%.1f", f.reply_hz()) + "/s, below " + pct +
                                                         " % of the baseline's " + fmt("%.1f", b.reply_hz()) + "/s");
  v.require(f.telemetry_hz() >= fraction * b.telemetry_hz(),
            "telemetry " + fmt("%.1f", f.telemetry_hz()) + " Hz, below " + pct + " % of the baseline's " +
                fmt("%.1f", b.telemetry_hz()) + " Hz");
}

class Baseline final : public Attack {
 public:
  std::string name() const override { return "baseline"; }
  std::string criterion() const override {
    return "no attack: welcomed within 2 s, >= 90 % of drives answered, telemetry >= 18 Hz, no deadman trip";
  }
  double ramp_s() const override { return 0.0; }
  void run(const AttackContext&, const std::atomic<bool>&) override {}
  Verdict judge(const Figures& f, const Figures&, const AttackContext&) override {
    Verdict v;
    require_operator_drives(v, f, 2000);
    v.require(f.telemetry_hz() >= 18.0, "telemetry " + fmt("%.1f", f.telemetry_hz()) + " Hz (machine too loaded?)");
    v.require(f.deadman_trips == 0, std::to_string(f.deadman_trips) + " deadman trips without any attack");
    return v;
  }
};

class AcceptFlood final : public Attack {
 public:
  std::string name() const override { return "accept-flood"; }
  std::string criterion() const override {
    return "obms at nofile 256, 400 idle connections: CPU < 30 %, log <= 300 lines, operator welcomed <= 2 s and driving";
  }
  common::Result<ObmsSetup> prepare() override {
    ObmsSetup s;
    s.nofile = kNofile;
    return s;
  }
  void run(const AttackContext& ctx, const std::atomic<bool>& stop) override {
    std::vector<int> fds;
    for (int i = 0; i < kConnections && !stop; ++i) {
      const int fd = open_idle_connection(ctx.port);
      if (fd >= 0) fds.push_back(fd);
      else ++failed_;
    }
    opened_ = static_cast<int>(fds.size());
    while (!stop) sleep_unless(stop, 100ms);
    close_all(fds);
  }
  Verdict judge(const Figures& f, const Figures&, const AttackContext&) override {
    Verdict v;
    v.require(f.cpu_pct < 30.0, "obms used " + fmt("%.0f", f.cpu_pct) + " % of a core (limit 30 %)");
    v.require(f.log_lines <= 300, "obms logged " + std::to_string(f.log_lines) + " lines (limit 300)");
    require_operator_drives(v, f, 2000);
    return v;
  }
  Json details() const override {
    return Json{{"nofile", kNofile}, {"connections_opened", opened_.load()}, {"connect_failures", failed_.load()}};
  }

 private:
  static constexpr int kNofile = 256;
  static constexpr int kConnections = 400;
  std::atomic<int> opened_{0};
  std::atomic<int> failed_{0};
};

class PreHelloFlood final : public Attack {
 public:
  std::string name() const override { return "pre-hello-flood"; }
  std::string criterion() const override {
    return "waves of 200 silent connections each second, held 3 s: operator welcomed <= 2 s and driving";
  }
  void run(const AttackContext& ctx, const std::atomic<bool>& stop) override {
    struct Wave {
      Clock::time_point opened;
      std::vector<int> fds;
    };
    std::vector<Wave> held;
    const int max_waves = static_cast<int>(ctx.seconds + ramp_s()) + 5;
    auto next = Clock::now();
    while (!stop && waves_ < max_waves) {
      Wave w{Clock::now(), {}};
      for (int i = 0; i < kPerWave; ++i) {
        const int fd = open_idle_connection(ctx.port);
        if (fd >= 0) w.fds.push_back(fd);
      }
      opened_ += static_cast<int>(w.fds.size());
      held.push_back(std::move(w));
      ++waves_;
      for (auto it = held.begin(); it != held.end();) {
        if (seconds_since(it->opened) >= kHoldS) {
          close_all(it->fds);
          it = held.erase(it);
        } else {
          ++it;
        }
      }
      next += 1s;
      sleep_unless(stop, std::chrono::duration_cast<std::chrono::milliseconds>(next - Clock::now()));
    }
    for (auto& w : held) close_all(w.fds);
  }
  Verdict judge(const Figures& f, const Figures&, const AttackContext&) override {
    Verdict v;
    require_operator_drives(v, f, 2000);
    return v;
  }
  Json details() const override {
    return Json{{"per_wave", kPerWave}, {"hold_s", kHoldS}, {"waves", waves_.load()}, {"connections_opened", opened_.load()}};
  }

 private:
  static constexpr int kPerWave = 200;
  static constexpr double kHoldS = 3.0;
  std::atomic<int> waves_{0};
  std::atomic<int> opened_{0};
};

class NameInjection final : public Attack {
 public:
  std::string name() const override { return "name-injection"; }
  std::string criterion() const override {
    return "hellos named with ESC, CR and a newline + forged line: no raw ESC and no forged line in obms's log";
  }
  double ramp_s() const override { return 0.5; }
  void run(const AttackContext& ctx, const std::atomic<bool>& stop) override {
    const std::vector<std::string> names{"abuse\x1b[2J\x1b[1;31mred",
                                         "abuse\n" + std::string(kForged) + " [critical] lease granted to attacker",
                                         "abuse\r\x1b]0;pwned\x07"};
    const int max_hellos = static_cast<int>((ctx.seconds + ramp_s()) * 4) + 4;
    for (int i = 0; i < max_hellos && !stop; ++i) {
      campaign::RawDriver raw;
      if (raw.connect(ctx.port)) {
        auto answer = raw.hello(
            Json{{"type", "hello"}, {"version", 1}, {"role", "monitor"}, {"name", names[static_cast<std::size_t>(i) % names.size()]}},
            2000ms);
        std::lock_guard lock(mutex_);
        ++answers_[answer ? (*answer).value("type", std::string("?")) +
                                ((*answer).contains("error") ? ":" + (*answer)["error"].value("code", std::string()) : "")
                          : answer.error().code];
      }
      sleep_unless(stop, 250ms);
    }
  }
  Verdict judge(const Figures&, const Figures&, const AttackContext& ctx) override {
    Verdict v;
    const std::string log = read_file(ctx.log_path, ctx.log_offset);
    esc_bytes_ = static_cast<int>(std::count(log.begin(), log.end(), '\x1b'));
    forged_lines_ = 0;
    for (std::size_t at = log.find(kForged); at != std::string::npos; at = log.find(kForged, at + 1)) {
      if (at == 0 || log[at - 1] == '\n' || log[at - 1] == '\r') ++forged_lines_;
    }
    v.require(esc_bytes_ == 0, "the log holds " + std::to_string(esc_bytes_) + " raw ESC bytes from client names");
    v.require(forged_lines_ == 0, "the log holds " + std::to_string(forged_lines_) + " forged lines starting '" + kForged + "'");
    return v;
  }
  Json details() const override {
    std::lock_guard lock(mutex_);
    Json a = Json::object();
    for (const auto& [k, n] : answers_) a[k] = n;
    return Json{{"answers", a}, {"log_esc_bytes", esc_bytes_}, {"log_forged_lines", forged_lines_}};
  }

 private:
  static constexpr const char* kForged = "FORGED-BY-ABUSE";
  mutable std::mutex mutex_;
  std::map<std::string, int> answers_;
  int esc_bytes_ = 0;
  int forged_lines_ = 0;
};

class MqttGarbage final : public Attack {
 public:
  ~MqttGarbage() override { close_broker(); }
  std::string name() const override { return "mqtt-garbage"; }
  std::string criterion() const override {
    return "garbage broker, reconnect 0.5..4 s: no attempts < 0.8 x min apart, <= 1.5 x doubling schedule + 1, <= 5 log lines/s";
  }
  double ramp_s() const override { return 0.0; }
  // A back-off of 0.5, 1, 2, 4 s only shows over several attempts.
  double min_window_s() const override { return 8.0; }
  common::Result<ObmsSetup> prepare() override {
    listen_fd_ = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    socklen_t len = sizeof a;
    if (listen_fd_ < 0 || ::bind(listen_fd_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_fd_, 16) != 0 ||
        ::getsockname(listen_fd_, reinterpret_cast<sockaddr*>(&a), &len) != 0)
      return common::fail("broker", std::string("cannot listen on 127.0.0.1: ") + std::strerror(errno));
    broker_port_ = ntohs(a.sin_port);
    started_ = Clock::now();
    broker_ = std::thread([this] { serve(); });
    ObmsSetup s;
    s.toml = "[mqtt]\nenabled = true\nbroker = \"127.0.0.1:" + std::to_string(broker_port_) +
             "\"\nname = \"abuse\"\nreconnect_min_s = " + fmt("%.1f", kMinS) + "\nreconnect_max_s = " + fmt("%.1f", kMaxS) + "\n";
    return s;
  }
  void run(const AttackContext&, const std::atomic<bool>& stop) override {
    while (!stop) sleep_unless(stop, 100ms);
  }
  Verdict judge(const Figures& f, const Figures&, const AttackContext&) override {
    close_broker();
    Verdict v;
    std::vector<double> at;
    {
      std::lock_guard lock(mutex_);
      at = attempts_s_;
    }
    v.require(!at.empty(), "obms never connected to the broker");
    double min_gap = 1e9;
    for (std::size_t i = 1; i < at.size(); ++i) min_gap = std::min(min_gap, at[i] - at[i - 1]);
    if (at.size() >= 2) {
      min_gap_s_ = min_gap;
      v.require(min_gap >= 0.8 * kMinS, "two attempts " + fmt("%.3f", min_gap) + " s apart (reconnect_min_s " + fmt("%.1f", kMinS) + ")");
    }
    if (!at.empty()) {
      // The attempts a doubling back-off allows from the first one to the end.
      const double span = seconds_since(started_) - at.front();
      int allowed = 1;
      double t = 0;
      for (double d = kMinS; allowed < 1000; d = std::min(2 * d, kMaxS)) {
        t += d;
        if (t > span) break;
        ++allowed;
      }
      allowed_ = allowed;
      v.require(static_cast<double>(at.size()) <= 1.5 * allowed + 1,
                std::to_string(at.size()) + " attempts in " + fmt("%.1f", span) + " s (a doubling back-off allows " +
                    std::to_string(allowed) + ")");
    }
    const double per_s = f.attack_s > 0 ? static_cast<double>(f.log_lines) / f.attack_s : 0;
    v.require(per_s <= 5.0, "obms logged " + fmt("%.1f", per_s) + " lines/s (limit 5)");
    return v;
  }
  Json details() const override {
    std::lock_guard lock(mutex_);
    return Json{{"broker_port", broker_port_}, {"reconnect_min_s", kMinS}, {"reconnect_max_s", kMaxS},
                {"attempts", attempts_s_.size()}, {"attempt_times_s", attempts_s_}, {"min_gap_s", min_gap_s_},
                {"doubling_allows", allowed_}};
  }

 private:
  static constexpr double kMinS = 0.5;
  static constexpr double kMaxS = 4.0;
  static constexpr int kMaxAttempts = 10000;

  void serve() {
    std::vector<std::pair<Clock::time_point, int>> held;  // mode 2: closed 1 s after the garbage
    static const char garbage[] = "\xff\xff\xff\xff\x7f garbage from abuse-campaign \x00\x01\x02";
    while (!stop_broker_) {
      for (auto it = held.begin(); it != held.end();) {
        if (seconds_since(it->first) >= 1.0) {
          ::close(it->second);
          it = held.erase(it);
        } else {
          ++it;
        }
      }
      pollfd p{listen_fd_, POLLIN, 0};
      if (::poll(&p, 1, 100) <= 0) continue;
      const int c = ::accept4(listen_fd_, nullptr, nullptr, SOCK_CLOEXEC);
      if (c < 0) continue;
      int mode = 0;
      {
        std::lock_guard lock(mutex_);
        if (attempts_s_.size() >= kMaxAttempts) {
          ::close(c);
          continue;
        }
        mode = static_cast<int>(attempts_s_.size() % 4);
        attempts_s_.push_back(seconds_since(started_));
      }
      if (mode == 3) {
        // A broker that accepts the session (CONNACK, return code 0) and
        // drops it at once: obms was connected, so it may start from
        // reconnect_min_s again, but never faster.
        pollfd in{c, POLLIN, 0};
        char connect_packet[512];
        if (::poll(&in, 1, 500) == 1) (void)::recv(c, connect_packet, sizeof connect_packet, 0);
        static const char connack[] = {0x20, 0x02, 0x00, 0x00};
        (void)::send(c, connack, sizeof connack, MSG_NOSIGNAL);
        std::this_thread::sleep_for(20ms);
        ::close(c);
        continue;
      }
      if (mode >= 1) (void)::send(c, garbage, sizeof garbage - 1, MSG_NOSIGNAL);
      if (mode == 2) held.emplace_back(Clock::now(), c);
      else ::close(c);
    }
    for (const auto& h : held) ::close(h.second);
  }
  void close_broker() {
    stop_broker_ = true;
    if (broker_.joinable()) broker_.join();
    if (listen_fd_ >= 0) ::close(listen_fd_);
    listen_fd_ = -1;
  }

  int listen_fd_ = -1;
  std::uint16_t broker_port_ = 0;
  Clock::time_point started_;
  std::atomic<bool> stop_broker_{false};
  std::thread broker_;
  mutable std::mutex mutex_;
  std::vector<double> attempts_s_;  // [s] since the broker opened
  double min_gap_s_ = -1;
  int allowed_ = 0;
};

/// One HTTP GET / on 127.0.0.1:port: the status code (0 = none) and the time [ms].
std::pair<int, double> http_get_root(std::uint16_t port, std::chrono::milliseconds timeout) {
  const auto t0 = Clock::now();
  const int fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return {0, 0.0};
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(port);
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  // SO_SNDTIMEO also bounds connect().
  timeval tv{static_cast<time_t>(timeout.count() / 1000), static_cast<suseconds_t>((timeout.count() % 1000) * 1000)};
  ::setsockopt(fd, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  ::setsockopt(fd, SOL_SOCKET, SO_SNDTIMEO, &tv, sizeof tv);
  int status = 0;
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0) {
    const std::string req = "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n";
    if (::send(fd, req.data(), req.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(req.size())) {
      char buf[256];
      const ssize_t n = ::recv(fd, buf, sizeof buf - 1, 0);
      if (n > 12) {
        buf[n] = 0;
        if (std::strncmp(buf, "HTTP/1.", 7) == 0) status = std::atoi(buf + 9);
      }
    }
  }
  ::close(fd);
  return {status, seconds_since(t0) * 1000.0};
}

class SilentWebSocket final : public Attack {
 public:
  std::string name() const override { return "silent-websocket"; }
  std::string criterion() const override {
    return "70 upgraded WebSockets that never read: GET / answered 200 within 1 s, operator >= 90 % of baseline";
  }
  common::Result<ObmsSetup> prepare() override {
    ObmsSetup s;
    s.foxglove = true;
    return s;
  }
  void run(const AttackContext& ctx, const std::atomic<bool>& stop) override {
    // The probe itself, before the sockets: shows that GET / is answered at all.
    before_ = http_get_root(ctx.foxglove_port, 2000ms);
    std::vector<int> fds;
    const std::string upgrade =
        "GET / HTTP/1.1\r\nHost: 127.0.0.1\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
        "Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n"
        "Sec-WebSocket-Protocol: foxglove.websocket.v1\r\n\r\n";
    for (int i = 0; i < kSockets && !stop; ++i) {
      const int fd = open_idle_connection(ctx.foxglove_port, 1024);
      if (fd < 0) continue;
      pollfd p{fd, POLLOUT, 0};
      if (::poll(&p, 1, 1000) == 1 && ::send(fd, upgrade.data(), upgrade.size(), MSG_NOSIGNAL) == static_cast<ssize_t>(upgrade.size()))
        ++upgraded_;
      fds.push_back(fd);
    }
    const int max_probes = static_cast<int>((ctx.seconds + ramp_s()) * 2) + 4;
    for (int i = 0; i < max_probes && !stop; ++i) {
      auto [status, ms] = http_get_root(ctx.foxglove_port, 2000ms);
      {
        std::lock_guard lock(mutex_);
        probes_.push_back({status, ms});
      }
      sleep_unless(stop, 500ms);
    }
    while (!stop) sleep_unless(stop, 100ms);
    close_all(fds);
  }
  Verdict judge(const Figures& f, const Figures& b, const AttackContext&) override {
    Verdict v;
    std::lock_guard lock(mutex_);
    v.require(before_.first == 200, "GET / before the sockets opened got " + std::to_string(before_.first) + " (0 = no answer)");
    v.require(!probes_.empty(), "no GET / was made");
    int bad = 0;
    double worst = 0;
    for (const auto& [status, ms] : probes_) {
      if (status != 200 || ms > 1000.0) ++bad;
      worst = std::max(worst, ms);
    }
    v.require(bad == 0, std::to_string(bad) + " of " + std::to_string(probes_.size()) +
                            " GET / not answered 200 within 1 s (slowest " + fmt("%.0f", worst) + " ms)");
    require_operator_drives(v, f, 2000);
    require_like_baseline(v, f, b, 0.9);
    v.require(f.deadman_trips <= b.deadman_trips, std::to_string(f.deadman_trips) + " deadman trips (baseline " +
                                                      std::to_string(b.deadman_trips) + ")");
    return v;
  }
  Json details() const override {
    std::lock_guard lock(mutex_);
    Json p = Json::array();
    for (const auto& [status, ms] : probes_) p.push_back(Json{{"status", status}, {"ms", ms}});
    return Json{{"sockets", kSockets},
                {"upgrades_sent", upgraded_.load()},
                {"get_root_before", Json{{"status", before_.first}, {"ms", before_.second}}},
                {"get_root", p}};
  }

 private:
  static constexpr int kSockets = 70;
  std::atomic<int> upgraded_{0};
  std::pair<int, double> before_{0, 0.0};
  mutable std::mutex mutex_;
  std::vector<std::pair<int, double>> probes_;
};

class BridgeFlood final : public Attack {
 public:
  explicit BridgeFlood(std::string command) : command_(std::move(command)) {}
  std::string name() const override { return "bridge-flood"; }
  std::string criterion() const override {
    return "external Foxglove subscription flood: drive replies and telemetry within 10 % of baseline, no deadman trip";
  }
  std::string skip_reason() const override {
    return command_.empty() ? "no --bridge-flood-cmd (or OBMS_ABUSE_BRIDGE_FLOOD_CMD) given" : "";
  }
  double ramp_s() const override { return 2.0; }
  common::Result<ObmsSetup> prepare() override {
    ObmsSetup s;
    s.foxglove = true;
    return s;
  }
  void run(const AttackContext& ctx, const std::atomic<bool>& stop) override {
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::setpgid(0, 0);
      ::setenv("OBMS_ABUSE_PORT", std::to_string(ctx.port).c_str(), 1);
      ::setenv("OBMS_ABUSE_FOXGLOVE_PORT", std::to_string(ctx.foxglove_port).c_str(), 1);
      ::setenv("OBMS_ABUSE_FOXGLOVE_URL", ("ws://127.0.0.1:" + std::to_string(ctx.foxglove_port)).c_str(), 1);
      ::setenv("OBMS_ABUSE_SECONDS", fmt("%.0f", std::ceil(ctx.seconds + ramp_s())).c_str(), 1);
      ::execl("/bin/sh", "sh", "-c", command_.c_str(), static_cast<char*>(nullptr));
      ::_exit(127);
    }
    if (pid < 0) {
      exit_ = "fork failed";
      return;
    }
    ::setpgid(pid, pid);
    int status = 0;
    bool done = false;
    while (!stop && !done) {
      done = ::waitpid(pid, &status, WNOHANG) == pid;
      if (!done) sleep_unless(stop, 50ms);
    }
    if (!done) {
      early_ = false;
      ::kill(-pid, SIGTERM);
      const auto deadline = Clock::now() + 3s;
      while (!done && Clock::now() < deadline) {
        done = ::waitpid(pid, &status, WNOHANG) == pid;
        if (!done) std::this_thread::sleep_for(20ms);
      }
      if (!done) {
        ::kill(-pid, SIGKILL);
        ::waitpid(pid, &status, 0);
      }
    }
    exit_ = WIFEXITED(status) ? "exit " + std::to_string(WEXITSTATUS(status)) : "signal " + std::to_string(WTERMSIG(status));
  }
  Verdict judge(const Figures& f, const Figures& b, const AttackContext&) override {
    Verdict v;
    v.require(!early_ || exit_ == "exit 0", "the flood command ended before the window did (" + exit_ + ")");
    require_operator_drives(v, f, 2000);
    require_like_baseline(v, f, b, 0.9);
    v.require(f.deadman_trips == 0 && f.deadman_events == 0,
              std::to_string(f.deadman_trips) + " deadman trips, " + std::to_string(f.deadman_events) + " deadman events");
    return v;
  }
  Json details() const override { return Json{{"command", command_}, {"ended_by_itself", early_}, {"status", exit_}}; }

 private:
  std::string command_;
  bool early_ = true;
  std::string exit_;
};

// ---------------------------------------------------------------- token matrix

/// The "other address" a client beyond 127.0.0.1 comes from: 127.0.0.2. It
/// reaches obms only when obms binds 0.0.0.0, and obms decides what a
/// tokenless control client may do by its listen address, not by the
/// peer's, so this exercises the same rule as a remote host would. Campaign
/// traffic stays on loopback (127.0.0.0/8): the machine's own interface
/// addresses are not used as targets.
std::string other_address() { return "127.0.0.2"; }

/// A control hello without token at host:port: "welcome", "challenge",
/// "error:<code>" or "unreachable: ...".
std::string control_hello_without_token(std::uint16_t port, const std::string& host, campaign::RawDriver& raw) {
  if (auto c = raw.connect(port, host, 1000ms); !c) return "unreachable: " + c.error().message;
  auto a = raw.hello(Json{{"type", "hello"}, {"version", 1}, {"role", "control"}, {"name", "abuse-no-token"}}, 2000ms);
  if (!a) return "no answer: " + a.error().code;
  const std::string type = (*a).value("type", "?");
  if (type == "error") return "error:" + (*a)["error"].value("code", std::string("?"));
  return type;
}

struct TokenCell {
  std::string tokens;
  std::string listen;
  Verdict verdict;
  Json facts;
};

TokenCell run_token_cell(const std::string& obms, const std::string& world, const fs::path& dir, const std::string& tokens,
                         const std::string& listen_host, const std::string& other) {
  TokenCell cell{tokens, listen_host, {}, Json::object()};
  const std::string control_token = "abuse-control-token";
  const std::string monitor_token = "abuse-monitor-token";
  const bool has_control = tokens == "control" || tokens == "both";
  const bool has_monitor = tokens == "monitor" || tokens == "both";
  ObmsSetup s;
  s.listen = "";
  s.toml = "[server]\nlisten = \"" + listen_host + ":0\"\n[auth]\ncontrol_token = \"" + (has_control ? control_token : "") +
           "\"\nmonitor_token = \"" + (has_monitor ? monitor_token : "") + "\"\n";
  const std::string name = "token-" + tokens + "-" + (listen_host == "0.0.0.0" ? "any" : "lo");
  auto o = start_obms(obms, world, dir, name, s);
  if (!o) {
    cell.facts["started"] = false;
    cell.facts["start_error"] = o.error().code + ": " + o.error().message.substr(0, 300);
    // Refusing to start is an allowed answer only where control would be open.
    cell.verdict.require(listen_host == "0.0.0.0" && !has_control,
                         "obms did not start where it should: " + o.error().code);
    return cell;
  }
  const std::uint16_t port = o->process->port();
  const std::string log = read_file(o->log_path);
  std::string serving;
  if (const auto at = log.find("obms serving on "); at != std::string::npos)
    serving = log.substr(at + 16, log.find_first_of(" \n", at + 16) - at - 16);
  const bool warned = log.find("warning") != std::string::npos && log.find("loopback") != std::string::npos;
  cell.facts["started"] = true;
  cell.facts["serving"] = serving;
  cell.facts["warned"] = warned;

  campaign::RawDriver beyond;
  const std::string beyond_answer = control_hello_without_token(port, other, beyond);
  beyond.close();
  const bool reachable = beyond_answer.rfind("unreachable", 0) != 0;
  cell.facts["other_address"] = other;
  cell.facts["control_without_token_at_other_address"] = beyond_answer;
  cell.verdict.require(!(reachable && !has_control),
                       "control reachable at " + other + " without a control token (" + beyond_answer + ")");
  cell.verdict.require(beyond_answer != "welcome" || has_control, "a control client without token was welcomed at " + other);
  if (listen_host == "0.0.0.0" && serving.rfind("127.", 0) == 0)
    cell.verdict.require(warned, "fell back to " + serving + " without a warning in the log");

  // On loopback: no token, answering a challenge with a wrong HMAC.
  campaign::RawDriver raw;
  std::string lo = control_hello_without_token(port, "127.0.0.1", raw);
  if (lo == "challenge") {
    (void)raw.write_line(Json{{"type", "auth"}, {"hmac", std::string(64, '0')}}.dump());
    auto a = raw.next_line(2000ms);
    lo = "challenge, wrong hmac -> " +
         (a ? (*a).value("type", std::string("?")) +
                  ((*a).contains("error") ? ":" + (*a)["error"].value("code", std::string()) : "")
            : a.error().code);
  }
  raw.close();
  cell.facts["control_without_token_at_127.0.0.1"] = lo;
  cell.verdict.require(!(has_control && lo.find("welcome") != std::string::npos),
                       "a control client without the control token got the lease (" + lo + ")");

  proto::ClientOptions co;
  co.port = port;
  co.role = proto::Role::control;
  co.name = "abuse-token";
  co.token = has_control ? control_token : "";
  co.takeover = true;
  auto right = proto::Client::connect(co);
  const bool lease = right && (*right)->welcome().lease;
  cell.facts["control_with_right_token"] = right ? (lease ? "welcome, lease" : "welcome, no lease") : right.error().code;
  cell.verdict.require(lease, "the right control token did not get the lease (" +
                                  (right ? std::string("no lease") : right.error().code + ": " + right.error().message) + ")");
  if (right) (*right)->close();
  o->process->stop();
  return cell;
}

// ---------------------------------------------------------------- the run

struct Row {
  std::string name;
  std::string criterion;
  std::string verdict;  // pass, FAIL, xfail, XPASS, skipped, error
  std::vector<std::string> reasons;
  std::optional<Figures> figures;
  Json details;
};

Row run_attack(Attack& attack, const std::string& obms, const std::string& world, const fs::path& dir, double seconds,
               const Figures& baseline, Figures* figures_out) {
  Row row{attack.name(), attack.criterion(), "", {}, std::nullopt, Json::object()};
  if (const auto why = attack.skip_reason(); !why.empty()) {
    row.verdict = "skipped";
    row.reasons.push_back(why);
    return row;
  }
  auto setup = attack.prepare();
  if (!setup) {
    row.verdict = "error";
    row.reasons.push_back(setup.error().code + ": " + setup.error().message);
    return row;
  }
  auto o = start_obms(obms, world, dir, attack.name(), *setup);
  if (!o) {
    row.verdict = "error";
    row.reasons.push_back("obms did not start: " + o.error().code + ": " + o.error().message);
    return row;
  }
  Monitor monitor;
  if (auto r = monitor.start(o->process->port()); !r) {
    row.verdict = "error";
    row.reasons.push_back("monitor: " + r.error().code + ": " + r.error().message);
    return row;
  }
  seconds = std::max(seconds, attack.min_window_s());
  AttackContext ctx{o->process->port(), o->foxglove_port, o->process->pid(), seconds, o->log_path, file_size_or_0(o->log_path)};
  const std::string stat_path = "/proc/" + std::to_string(ctx.obms_pid) + "/stat";
  Figures f;
  {
    RssSampler rss(ctx.obms_pid);
    const auto t0 = Clock::now();
    const double cpu0 = campaign::cpu_seconds(stat_path);
    std::atomic<bool> stop{false};
    std::thread attacker([&] { attack.run(ctx, stop); });
    std::this_thread::sleep_for(std::chrono::duration<double>(attack.ramp_s()));
    operate(ctx.port, seconds, monitor, f);
    const double cpu1 = campaign::cpu_seconds(stat_path);
    f.attack_s = seconds_since(t0);
    stop = true;
    attacker.join();
    f.obms_alive = ::kill(ctx.obms_pid, 0) == 0 && cpu1 >= 0;
    if (cpu0 >= 0 && cpu1 >= 0) f.cpu_pct = 100.0 * (cpu1 - cpu0) / f.attack_s;
    f.rss_mb_max = rss.max_mb();
    std::tie(f.log_lines, f.log_bytes) = count_lines(ctx.log_path, ctx.log_offset);
  }
  monitor.stop();
  Verdict v = attack.judge(f, baseline, ctx);
  v.require(f.obms_alive, "obms died during the attack (log: " + o->log_path + ")");
  const int status = o->process->stop();
  row.details = attack.details();
  row.details["obms_exit_status"] = status;
  row.verdict = v.pass ? "pass" : "FAIL";
  row.reasons = v.reasons;
  row.figures = f;
  if (figures_out != nullptr) *figures_out = f;
  return row;
}

Row run_token_matrix(const std::string& obms, const std::string& world, const fs::path& dir, std::vector<Row>& cells) {
  Row row{"token-matrix", "control beyond loopback needs a control token (else refuse or fall back loudly); no lease without it",
          "", {}, std::nullopt, Json::object()};
  const std::string other = other_address();
  bool pass = true;
  Json cj = Json::array();
  for (const std::string listen : {"127.0.0.1", "0.0.0.0"}) {
    for (const std::string tokens : {"none", "monitor", "control", "both"}) {
      TokenCell c = run_token_cell(obms, world, dir, tokens, listen, other);
      Row r{"  " + tokens + "@" + listen, "", c.verdict.pass ? "pass" : "FAIL", c.verdict.reasons, std::nullopt, c.facts};
      pass = pass && c.verdict.pass;
      for (const auto& why : c.verdict.reasons) row.reasons.push_back(tokens + "@" + listen + ": " + why);
      Json j = c.facts;
      j["tokens"] = tokens;
      j["listen"] = listen;
      j["verdict"] = r.verdict;
      j["reasons"] = c.verdict.reasons;
      cj.push_back(j);
      cells.push_back(std::move(r));
    }
  }
  row.verdict = pass ? "pass" : "FAIL";
  row.details = Json{{"other_address", other}, {"cells", cj}};
  return row;
}

std::string beside_self(const std::string& name) {
  return (fs::read_symlink("/proc/self/exe").parent_path() / name).string();
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::stringstream in(s);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!item.empty()) out.push_back(item);
  }
  return out;
}

const std::vector<std::string> kAttackNames{"accept-flood",   "pre-hello-flood",  "token-matrix", "name-injection",
                                            "mqtt-garbage",   "silent-websocket", "bridge-flood"};

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "Abuse campaign (issue 27): attacks against a real obms on loopback while an operator drives and a monitor watches.\n"
      "The top of tools/campaign/abuse_campaign.cpp says how each is measured and judged."};
  app.set_version_flag("--version", common::version_line("abuse-campaign"));
  std::string obms = beside_self("obms");
  std::string world = "etc/worlds/corridor.json";
  double seconds = 10.0;
  bool short_run = false;
  std::string json_path;
  std::string attacks_arg;
  std::string expect_fail_arg;
  std::string bridge_cmd;
  bool keep = false;
  if (const char* e = std::getenv("OBMS_ABUSE_BRIDGE_FLOOD_CMD")) bridge_cmd = e;
  app.add_option("--obms", obms, "the obms binary under test (default: beside this one)");
  app.add_option("--world", world, "world file for the simulator");
  app.add_option("--seconds", seconds, "measured window per attack [s] (default 10)")->check(CLI::Range(1.0, 600.0));
  app.add_flag("--short", short_run, "CI length: a 3 s window per attack (overrides --seconds)");
  app.add_option("--json", json_path, "also write every row, figure and detail to this JSON file");
  app.add_option("--attacks", attacks_arg, "comma-separated attacks to run (default all): accept-flood, pre-hello-flood, "
                                           "token-matrix, name-injection, mqtt-garbage, silent-websocket, bridge-flood");
  app.add_option("--expect-fail", expect_fail_arg,
                 "comma-separated attacks known to fail today: their failure is reported as xfail and does not fail "
                 "the run (a pass is reported as XPASS: take it off the list)");
  app.add_option("--bridge-flood-cmd", bridge_cmd,
                 "shell command for bridge-flood (env OBMS_ABUSE_PORT, OBMS_ABUSE_FOXGLOVE_PORT, "
                 "OBMS_ABUSE_FOXGLOVE_URL, OBMS_ABUSE_SECONDS); default env OBMS_ABUSE_BRIDGE_FLOOD_CMD; none = skipped");
  app.add_flag("--keep", keep, "keep the temporary directory (obms logs, settings, databases)");
  CLI11_PARSE(app, argc, argv);
  if (short_run) seconds = 3.0;

  std::vector<std::string> selected = attacks_arg.empty() ? kAttackNames : split_list(attacks_arg);
  for (const auto& a : selected) {
    if (std::find(kAttackNames.begin(), kAttackNames.end(), a) == kAttackNames.end()) {
      std::fprintf(stderr, "abuse-campaign: unknown attack '%s' (see --help)\n", a.c_str());
      return 2;
    }
  }
  const auto expect_list = split_list(expect_fail_arg);
  const std::set<std::string> expect_fail(expect_list.begin(), expect_list.end());
  for (const auto& a : expect_fail) {
    if (std::find(kAttackNames.begin(), kAttackNames.end(), a) == kAttackNames.end()) {
      std::fprintf(stderr, "abuse-campaign: unknown attack '%s' in --expect-fail\n", a.c_str());
      return 2;
    }
  }
  if (::access(obms.c_str(), X_OK) != 0) {
    std::fprintf(stderr, "abuse-campaign: %s is not an executable obms\n", obms.c_str());
    return 2;
  }
  ::signal(SIGPIPE, SIG_IGN);
  // The floods hold a few hundred sockets of our own.
  rlimit nofile{};
  if (::getrlimit(RLIMIT_NOFILE, &nofile) == 0 && nofile.rlim_cur < nofile.rlim_max) {
    nofile.rlim_cur = std::min<rlim_t>(nofile.rlim_max, 65536);
    ::setrlimit(RLIMIT_NOFILE, &nofile);
  }
  char tmpl[] = "/tmp/obms-abuse.XXXXXX";
  const char* tmp_env = std::getenv("TMPDIR");
  std::string pattern = std::string(tmp_env != nullptr ? tmp_env : "/tmp") + "/obms-abuse.XXXXXX";
  std::vector<char> buf(pattern.begin(), pattern.end());
  buf.push_back('\0');
  const char* made = ::mkdtemp(buf.data());
  if (made == nullptr) made = ::mkdtemp(tmpl);
  if (made == nullptr) {
    std::fprintf(stderr, "abuse-campaign: cannot make a temporary directory\n");
    return 2;
  }
  const fs::path dir(made);
  std::printf("abuse-campaign: obms %s, window %.0f s per attack, logs in %s\n", obms.c_str(), seconds, dir.c_str());
  std::fflush(stdout);

  std::vector<Row> rows;
  std::vector<Row> cells;
  Figures baseline;
  {
    Baseline b;
    rows.push_back(run_attack(b, obms, world, dir, seconds, baseline, &baseline));
  }
  for (const auto& name : selected) {
    std::printf("abuse-campaign: %s ...\n", name.c_str());
    std::fflush(stdout);
    if (name == "token-matrix") {
      rows.push_back(run_token_matrix(obms, world, dir, cells));
      continue;
    }
    std::unique_ptr<Attack> a;
    if (name == "accept-flood") a = std::make_unique<AcceptFlood>();
    else if (name == "pre-hello-flood") a = std::make_unique<PreHelloFlood>();
    else if (name == "name-injection") a = std::make_unique<NameInjection>();
    else if (name == "mqtt-garbage") a = std::make_unique<MqttGarbage>();
    else if (name == "silent-websocket") a = std::make_unique<SilentWebSocket>();
    else a = std::make_unique<BridgeFlood>(bridge_cmd);
    rows.push_back(run_attack(*a, obms, world, dir, seconds, baseline, nullptr));
  }

  int failed = 0;
  for (auto& r : rows) {
    if (expect_fail.count(r.name) != 0) {
      if (r.verdict == "FAIL") r.verdict = "xfail";
      else if (r.verdict == "pass") r.verdict = "XPASS";
    }
    if (r.verdict == "FAIL" || r.verdict == "error") ++failed;
  }

  std::printf("\n%-18s %12s %8s %7s %8s %6s %7s %9s %8s  %s\n", "attack", "drive rep/sent", "tele Hz", "gap ms", "deadman",
              "CPU %", "RSS MB", "log lines", "welc ms", "verdict");
  for (const auto& r : rows) {
    if (r.figures) {
      const Figures& f = *r.figures;
      const std::string reps = std::to_string(f.drive_replies) + "/" + std::to_string(f.drive_sent);
      std::printf("%-18s %14s %8.1f %7.0f %8d %6.1f %7.1f %9llu %8.0f  %s\n", r.name.c_str(), reps.c_str(), f.telemetry_hz(),
                  f.max_gap_ms, f.deadman_trips, f.cpu_pct, f.rss_mb_max, static_cast<unsigned long long>(f.log_lines),
                  f.welcome_ms, r.verdict.c_str());
    } else {
      std::printf("%-18s %14s %8s %7s %8s %6s %7s %9s %8s  %s\n", r.name.c_str(), "-", "-", "-", "-", "-", "-", "-", "-",
                  r.verdict.c_str());
    }
    if (r.name == "token-matrix") {
      for (const auto& c : cells) std::printf("%-18s %s %s\n", c.name.c_str(), c.verdict.c_str(), c.details.dump().c_str());
    }
  }
  std::printf("\n");
  for (const auto& r : rows) {
    std::printf("%s [%s]: %s\n", r.name.c_str(), r.verdict.c_str(), r.criterion.c_str());
    for (const auto& why : r.reasons) std::printf("    - %s\n", why.c_str());
    if (r.figures && !r.figures->drive_errors.empty()) {
      std::printf("    drive errors:");
      for (const auto& [k, n] : r.figures->drive_errors) std::printf(" %s %llu", k.c_str(), static_cast<unsigned long long>(n));
      std::printf("\n");
    }
    if (!r.details.empty() && r.name != "token-matrix") std::printf("    details: %s\n", r.details.dump().c_str());
  }
  std::printf("\nabuse-campaign: %d failed (not expected)\n", failed);

  if (!json_path.empty()) {
    Json out{{"obms", obms}, {"window_s", seconds}, {"failed", failed}, {"attacks", Json::array()}};
    for (const auto& r : rows) {
      Json j{{"name", r.name}, {"criterion", r.criterion}, {"verdict", r.verdict}, {"reasons", r.reasons}, {"details", r.details}};
      if (r.figures) j["figures"] = r.figures->to_json();
      out["attacks"].push_back(j);
    }
    std::ofstream(json_path) << out.dump(2) << "\n";
  }
  std::error_code ec;
  if (keep) std::printf("abuse-campaign: kept %s\n", dir.c_str());
  else fs::remove_all(dir, ec);
  return failed == 0 ? 0 : 1;
}

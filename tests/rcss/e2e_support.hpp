#pragma once
// End-to-end test support: the real obms binary on the simulated backend,
// started as a child process on an ephemeral port in a temporary directory
// with its own config and tokens; rcss run as a child process with a clean
// environment; a monitor connection (the real client library) to watch the
// robot's telemetry.

#include <sys/types.h>

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "proto/client.hpp"
#include "tests/support/temp_dir.hpp"

namespace rcss_e2e {

using namespace std::chrono_literals;

inline const std::string kControlToken = "control-token-e2e";
inline const std::string kMonitorToken = "monitor-token-e2e";

/// The test's temporary directory (tests/support/temp_dir.hpp).
using obms_test::TempDir;

/// Reads a whole file ("" when missing).
std::string read_file(const std::string& path);

/// A child process with stdout/stderr captured to files.
class Child {
 public:
  Child(pid_t pid, std::string out_path, std::string err_path) : pid_(pid), out_(std::move(out_path)), err_(std::move(err_path)) {}
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Waits up to `timeout` for the exit; true when it exited.
  bool wait(std::chrono::milliseconds timeout);
  /// Sends a signal (if still running).
  void signal(int sig) const;
  [[nodiscard]] bool running();
  [[nodiscard]] pid_t pid() const { return pid_; }
  /// Exit status when it exited normally, else -1.
  [[nodiscard]] int exit_code() const;
  /// The signal that ended it, else 0.
  [[nodiscard]] int term_signal() const;
  [[nodiscard]] std::string out() const { return read_file(out_); }
  [[nodiscard]] std::string err() const { return read_file(err_); }

 private:
  pid_t pid_;
  std::string out_;
  std::string err_;
  bool reaped_ = false;
  int status_ = 0;
};

/// Options for a child: argv, extra environment, stdin fd (-1 = /dev/null).
struct Spawn {
  std::vector<std::string> argv;
  std::map<std::string, std::string> env;
  int stdin_fd = -1;
  std::string dir;  ///< where stdout/stderr files go
  std::string tag;  ///< file name prefix
};

/// Starts a child.
std::unique_ptr<Child> spawn(const Spawn& s);

/// obms on the sim backend in a temp dir.
class Daemon {
 public:
  /// Starts obms with tokens for both roles, takeover and monitor estop
  /// allowed, models in the temp dir. `port` 0 = ephemeral. `extra_toml` is
  /// appended to its config (more sections, e.g. a learner preset).
  explicit Daemon(const TempDir& dir, std::uint16_t port = 0, const std::string& tag = "obms", bool with_db = false,
                  const std::string& extra_toml = "");
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;
  /// True once it serves.
  [[nodiscard]] bool ok() const { return port_ != 0; }
  [[nodiscard]] std::uint16_t port() const { return port_; }
  [[nodiscard]] std::string address() const { return "127.0.0.1:" + std::to_string(port_); }
  /// Stops it (SIGTERM, then SIGKILL after 5 s).
  void stop();
  /// Kills it with SIGKILL (a crash or a pulled cable, as the client sees it).
  void kill();
  /// Its log so far.
  [[nodiscard]] std::string log() const { return child_ ? child_->err() : std::string(); }
  [[nodiscard]] std::string model_dir() const { return model_dir_; }

 private:
  std::unique_ptr<Child> child_;
  std::uint16_t port_ = 0;
  std::string model_dir_;
};

/// Result of a finished rcss run.
struct RunResult {
  int exit_code = -1;  ///< -1 when killed by a signal or timed out
  int signal = 0;
  std::string out;
  std::string err;
};

/// The environment every rcss child gets: HOME in the temp dir (no user
/// config), RCSS_CONNECT to the daemon, the two token files.
std::map<std::string, std::string> rcss_env(const TempDir& dir, const Daemon& daemon);

/// Path of the rcss binary.
std::string rcss_binary();

/// Runs rcss to completion (killed after `timeout`).
RunResult run_rcss(const TempDir& dir, const Daemon& daemon, std::vector<std::string> args,
                   std::chrono::milliseconds timeout = 15s, std::map<std::string, std::string> extra_env = {});

/// Starts rcss without waiting.
std::unique_ptr<Child> start_rcss(const TempDir& dir, const Daemon& daemon, std::vector<std::string> args,
                                  int stdin_fd = -1, std::map<std::string, std::string> extra_env = {});

/// A monitor connection subscribed to every tick.
std::unique_ptr<proto::Client> watch(const Daemon& daemon);

/// Reads telemetry until `pred` holds (returns that message) or the timeout.
std::optional<proto::Telemetry> wait_for(proto::Client& client, const std::function<bool(const proto::Telemetry&)>& pred,
                                         std::chrono::milliseconds timeout);

/// Number of lines in `text` (stderr "one clear line" checks).
std::size_t line_count(const std::string& text);

}  // namespace rcss_e2e

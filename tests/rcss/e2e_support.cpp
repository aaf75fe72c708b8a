#include "e2e_support.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "tests/support/eventually.hpp"

extern char** environ;

namespace rcss_e2e {

namespace fs = std::filesystem;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Child::~Child() {
  if (!reaped_) {
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status_, 0);
  }
}

bool Child::wait(std::chrono::milliseconds timeout) {
  return obms_test::eventually([&] {
    if (!reaped_ && ::waitpid(pid_, &status_, WNOHANG) == pid_) reaped_ = true;
    return reaped_;
  }, timeout);
}

void Child::signal(int sig) const {
  if (!reaped_) ::kill(pid_, sig);
}

bool Child::running() { return !wait(0ms); }

int Child::exit_code() const { return reaped_ && WIFEXITED(status_) ? WEXITSTATUS(status_) : -1; }

int Child::term_signal() const { return reaped_ && WIFSIGNALED(status_) ? WTERMSIG(status_) : 0; }

std::unique_ptr<Child> spawn(const Spawn& s) {
  static int counter = 0;
  const std::string base = s.dir + "/" + s.tag + "-" + std::to_string(++counter);
  const std::string out = base + ".out";
  const std::string err = base + ".err";
  // Everything the child needs is prepared before fork (no allocation after).
  std::vector<std::string> env_strings;
  for (char** e = environ; *e != nullptr; ++e) {
    const std::string kv(*e);
    const std::string key = kv.substr(0, kv.find('='));
    if (key.rfind("RCSS_", 0) == 0 || key == "HOME" || key == "XDG_CONFIG_HOME" || s.env.count(key) != 0) continue;
    env_strings.push_back(kv);
  }
  for (const auto& [k, v] : s.env) env_strings.push_back(k + "=" + v);
  std::vector<char*> envp;
  for (auto& e : env_strings) envp.push_back(e.data());
  envp.push_back(nullptr);
  std::vector<std::string> args = s.argv;
  std::vector<char*> argv;
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);

  const pid_t pid = ::fork();
  if (pid == 0) {
    const int o = ::open(out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int e = ::open(err.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0600);
    const int i = s.stdin_fd >= 0 ? s.stdin_fd : ::open("/dev/null", O_RDONLY);
    ::dup2(i, 0);
    ::dup2(o, 1);
    ::dup2(e, 2);
    // Default signal dispositions and mask for the child.
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);
    ::execve(argv[0], argv.data(), envp.data());
    ::_exit(127);
  }
  return std::make_unique<Child>(pid, out, err);
}

Daemon::Daemon(const TempDir& dir, std::uint16_t port, const std::string& tag, bool with_db,
               const std::string& extra_toml) {
  model_dir_ = dir.file("models-" + tag);
  fs::create_directories(model_dir_);
  const std::string config = dir.write(tag + ".toml",
                                       "[server]\n"
                                       "allow_takeover = true\n"
                                       "monitor_may_estop = true\n"
                                       "[auth]\n"
                                       "control_token = \"" + kControlToken + "\"\n"
                                       "monitor_token = \"" + kMonitorToken + "\"\n"
                                       "[model]\n"
                                       "dir = \"" + model_dir_ + "\"\n" + extra_toml);
  Spawn s;
  s.argv = {std::string(OBMS_BINARY_DIR) + "/bin/obms", "--config", config, "--hal", "sim", "--world",
            std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json", "--listen",
            "127.0.0.1:" + std::to_string(port), "--clock", "real"};
  if (with_db) {
    s.argv.push_back("--db");
    s.argv.push_back(dir.file(tag + ".db"));
  }
  s.dir = dir.dir().string();
  s.tag = tag;
  child_ = spawn(s);
  // The log says where it serves: "obms serving on 127.0.0.1:PORT".
  const std::regex serving(R"(serving on 127\.0\.0\.1:(\d+))");
  (void)obms_test::eventually([&] {
    std::smatch m;
    const std::string log = child_->err();
    if (std::regex_search(log, m, serving)) {
      port_ = static_cast<std::uint16_t>(std::stoi(m[1].str()));
      return true;
    }
    return !child_->running();
  }, 15s);
}

Daemon::~Daemon() { stop(); }

void Daemon::stop() {
  if (!child_) return;
  child_->signal(SIGTERM);
  if (!child_->wait(5s)) child_->signal(SIGKILL);
  child_->wait(5s);
}

void Daemon::kill() {
  if (!child_) return;
  child_->signal(SIGKILL);
  child_->wait(5s);
}

std::string rcss_binary() { return std::string(OBMS_BINARY_DIR) + "/bin/rcss"; }

std::map<std::string, std::string> rcss_env(const TempDir& dir, const Daemon& daemon) {
  const std::string home = dir.file("home");
  fs::create_directories(home);
  return {{"HOME", home},
          {"RCSS_CONNECT", daemon.address()},
          {"RCSS_TOKEN_FILE", dir.write("control.token", kControlToken + "\n")},
          {"RCSS_MONITOR_TOKEN_FILE", dir.write("monitor.token", kMonitorToken + "\n")}};
}

std::unique_ptr<Child> start_rcss(const TempDir& dir, const Daemon& daemon, std::vector<std::string> args,
                                  int stdin_fd, std::map<std::string, std::string> extra_env) {
  Spawn s;
  s.argv.push_back(rcss_binary());
  for (auto& a : args) s.argv.push_back(std::move(a));
  s.env = rcss_env(dir, daemon);
  for (auto& [k, v] : extra_env) s.env[k] = v;
  s.stdin_fd = stdin_fd;
  s.dir = dir.dir().string();
  s.tag = "rcss";
  return spawn(s);
}

RunResult run_rcss(const TempDir& dir, const Daemon& daemon, std::vector<std::string> args,
                   std::chrono::milliseconds timeout, std::map<std::string, std::string> extra_env) {
  auto child = start_rcss(dir, daemon, std::move(args), -1, std::move(extra_env));
  RunResult r;
  if (!child->wait(timeout)) {
    child->signal(SIGKILL);
    child->wait(5s);
    r.err = "(timed out) " + child->err();
    return r;
  }
  r.exit_code = child->exit_code();
  r.signal = child->term_signal();
  r.out = child->out();
  r.err = child->err();
  return r;
}

std::unique_ptr<proto::Client> watch(const Daemon& daemon) {
  proto::ClientOptions o;
  o.port = daemon.port();
  o.role = proto::Role::monitor;
  o.name = "e2e-watch";
  o.token = kMonitorToken;
  auto c = proto::Client::connect(o);
  if (!c) return nullptr;
  if (!(*c)->subscribe(1000.0)) return nullptr;
  return std::move(*c);
}

std::optional<proto::Telemetry> wait_for(proto::Client& client, const std::function<bool(const proto::Telemetry&)>& pred,
                                         std::chrono::milliseconds timeout) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    auto t = client.next_telemetry(50ms);
    if (t && pred(*t)) return t;
  }
  return std::nullopt;
}

std::size_t line_count(const std::string& text) {
  return static_cast<std::size_t>(std::count(text.begin(), text.end(), '\n'));
}

}  // namespace rcss_e2e

#include "tools/experiment/daemon_process.hpp"

#include <fcntl.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <deque>
#include <fstream>
#include <regex>
#include <thread>

namespace experiment {

std::string tail_of_file(const std::string& path, std::size_t lines) {
  std::ifstream in(path);
  std::deque<std::string> last;
  std::string line;
  while (std::getline(in, line)) {
    last.push_back(line);
    if (last.size() > lines) last.pop_front();
  }
  std::string out;
  for (const auto& l : last) out += (out.empty() ? "" : " | ") + l;
  return out;
}

namespace {

// Exit status of a reaped child: its code, or 128 + the signal.
int decode_status(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

}  // namespace

common::Result<std::unique_ptr<DaemonProcess>> DaemonProcess::start(const std::string& binary,
                                                                     const std::vector<std::string>& args,
                                                                     const std::string& log_path,
                                                                     std::chrono::milliseconds timeout) {
  if (::access(binary.c_str(), X_OK) != 0) {
    return common::fail("spawn", "obms binary '" + binary + "' is not executable: " + std::strerror(errno) +
                                     " (build it: cmake --build build --target obms, or pass --obms PATH)");
  }
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) return common::fail("spawn", "cannot create log file " + log_path + ": " + std::strerror(errno));

  std::vector<std::string> argv_store;
  argv_store.push_back(binary);
  argv_store.insert(argv_store.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_store) argv.push_back(a.data());
  argv.push_back(nullptr);

  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    return common::fail("spawn", std::string("fork failed: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Child: only async-signal-safe calls until exec.
    ::prctl(PR_SET_PDEATHSIG, SIGTERM);
    if (::getppid() != parent) ::_exit(127);
    ::dup2(log_fd, STDOUT_FILENO);
    ::dup2(log_fd, STDERR_FILENO);
    const int null_fd = ::open("/dev/null", O_RDONLY);
    if (null_fd >= 0) ::dup2(null_fd, STDIN_FILENO);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  ::close(log_fd);
  std::unique_ptr<DaemonProcess> daemon(new DaemonProcess(pid, log_path));

  const std::regex serving(R"(obms serving on \S*:([0-9]+))");
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      daemon->exit_status_ = decode_status(status);
      return common::fail("daemon_exited", "obms exited with status " + std::to_string(daemon->exit_status_) +
                                               " before serving; its log (" + log_path +
                                               "): " + tail_of_file(log_path, 6));
    }
    std::ifstream in(log_path);
    std::string line;
    while (std::getline(in, line)) {
      std::smatch m;
      if (std::regex_search(line, m, serving)) {
        daemon->port_ = static_cast<std::uint16_t>(std::stoul(m[1].str()));
        return daemon;
      }
    }
    if (std::chrono::steady_clock::now() > deadline) {
      return common::fail("timeout", "obms did not report serving within " + std::to_string(timeout.count()) +
                                         " ms; its log (" + log_path + "): " + tail_of_file(log_path, 6));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
}

int DaemonProcess::stop(std::chrono::milliseconds grace) {
  if (exit_status_ >= 0 || pid_ <= 0) return exit_status_;
  ::kill(pid_, SIGTERM);
  const auto deadline = std::chrono::steady_clock::now() + grace;
  int status = 0;
  for (;;) {
    const pid_t r = ::waitpid(pid_, &status, WNOHANG);
    if (r == pid_) break;
    if (r < 0) return exit_status_ = -1;
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, &status, 0);
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  exit_status_ = decode_status(status);
  return exit_status_;
}

DaemonProcess::~DaemonProcess() { stop(); }

}  // namespace experiment

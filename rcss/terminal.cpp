#include "rcss/terminal.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstdlib>
#include <cstring>

namespace rcss {
namespace {

// State the signal handler and the atexit hook need; only plain data of
// lock-free types, as async-signal safety requires.
std::atomic<int> g_tty_fd{-1};          // -1 = no raw terminal active
termios g_saved_termios{};              // written before g_tty_fd is set
std::atomic<int> g_signal_pipe{-1};     // write end of SignalWatch's pipe
std::atomic<bool> g_atexit_registered{false};

constexpr int kWatched[5] = {SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGTSTP};

void restore_terminal_now() noexcept {
  const int fd = g_tty_fd.load();
  if (fd >= 0) ::tcsetattr(fd, TCSANOW, &g_saved_termios);  // never wait in a handler
}

extern "C" void rcss_atexit_restore() { restore_terminal_now(); }

extern "C" void rcss_signal_handler(int signal) {
  const int saved_errno = errno;
  restore_terminal_now();
  const int pipe_fd = g_signal_pipe.load();
  if (pipe_fd >= 0) {
    const auto byte = static_cast<unsigned char>(signal);
    // A full pipe already holds a pending signal; losing this one is fine.
    [[maybe_unused]] const ssize_t n = ::write(pipe_fd, &byte, 1);
  }
  errno = saved_errno;
}

void install_handler(int signal, struct sigaction* previous) noexcept {
  struct sigaction action {};
  action.sa_handler = rcss_signal_handler;
  sigemptyset(&action.sa_mask);
  action.sa_flags = is_terminating(signal) ? SA_RESETHAND : 0;
  ::sigaction(signal, &action, previous);
}

}  // namespace

bool is_terminating(int signal) noexcept {
  return signal == SIGINT || signal == SIGTERM || signal == SIGHUP || signal == SIGQUIT;
}

RawTerminal::RawTerminal(int fd, const termios& saved) noexcept : fd_(fd), saved_(saved), raw_(saved) {
  raw_.c_iflag &= ~static_cast<tcflag_t>(BRKINT | ICRNL | INPCK | ISTRIP | IXON);
  raw_.c_lflag &= ~static_cast<tcflag_t>(ECHO | ICANON | IEXTEN | ISIG);
  raw_.c_cflag |= CS8;
  raw_.c_cc[VMIN] = 0;  // the loop polls; reads never block
  raw_.c_cc[VTIME] = 0;
}

common::Result<std::unique_ptr<RawTerminal>> RawTerminal::enter(int fd) {
  if (!::isatty(fd)) {
    return common::fail("terminal", "keyboard teleoperation needs a terminal on stdin "
                                    "(use --joystick or --left/--right/--for in scripts)");
  }
  if (g_tty_fd.load() >= 0) return common::fail("terminal", "the terminal is already in raw mode");
  termios saved{};
  if (::tcgetattr(fd, &saved) != 0) {
    return common::fail("terminal", std::string("cannot read terminal settings: ") + std::strerror(errno));
  }
  std::unique_ptr<RawTerminal> term(new RawTerminal(fd, saved));
  g_saved_termios = saved;
  g_tty_fd.store(fd);
  if (!g_atexit_registered.exchange(true)) std::atexit(rcss_atexit_restore);
  if (::tcsetattr(fd, TCSAFLUSH, &term->raw_) != 0) {
    const int e = errno;
    g_tty_fd.store(-1);
    return common::fail("terminal", std::string("cannot enter raw mode: ") + std::strerror(e));
  }
  return term;
}

RawTerminal::~RawTerminal() {
  restore();
  g_tty_fd.store(-1);
}

void RawTerminal::restore() noexcept { ::tcsetattr(fd_, TCSAFLUSH, &saved_); }

void RawTerminal::reapply() noexcept { ::tcsetattr(fd_, TCSAFLUSH, &raw_); }

SignalWatch::SignalWatch(common::UniqueFd read_end, common::UniqueFd write_end) noexcept
    : read_end_(std::move(read_end)), write_end_(std::move(write_end)) {}

common::Result<std::unique_ptr<SignalWatch>> SignalWatch::install() {
  int fds[2] = {-1, -1};
  if (::pipe2(fds, O_CLOEXEC | O_NONBLOCK) != 0) {
    return common::fail("signal", std::string("cannot create signal pipe: ") + std::strerror(errno));
  }
  std::unique_ptr<SignalWatch> watch(new SignalWatch(common::UniqueFd(fds[0]), common::UniqueFd(fds[1])));
  g_signal_pipe.store(fds[1]);
  for (int i = 0; i < 5; ++i) install_handler(kWatched[i], &watch->previous_[i]);
  return watch;
}

SignalWatch::~SignalWatch() {
  for (int i = 0; i < 5; ++i) ::sigaction(kWatched[i], &previous_[i], nullptr);
  g_signal_pipe.store(-1);
}

int SignalWatch::take() noexcept {
  unsigned char byte = 0;
  const ssize_t n = ::read(read_end_.get(), &byte, 1);
  return n == 1 ? static_cast<int>(byte) : 0;
}

void SignalWatch::suspend_self() noexcept {
  struct sigaction deflt {};
  deflt.sa_handler = SIG_DFL;
  sigemptyset(&deflt.sa_mask);
  ::sigaction(SIGTSTP, &deflt, nullptr);
  ::raise(SIGTSTP);  // stops here until SIGCONT
  install_handler(SIGTSTP, nullptr);
}

void reraise(int signal) noexcept {
  restore_terminal_now();
  struct sigaction deflt {};
  deflt.sa_handler = SIG_DFL;
  sigemptyset(&deflt.sa_mask);
  ::sigaction(signal, &deflt, nullptr);
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, signal);
  ::sigprocmask(SIG_UNBLOCK, &set, nullptr);
  ::raise(signal);
  std::_Exit(128 + signal);  // only if the default action did not end us
}

}  // namespace rcss

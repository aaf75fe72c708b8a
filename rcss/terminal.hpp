#pragma once
// The terminal in raw mode for keyboard teleoperation, restored on every
// exit path: the destructor (normal return, exception unwinding), an atexit
// hook (std::exit), and the signal handlers of SignalWatch, which restore the
// saved settings inside the handler itself (tcsetattr is async-signal-safe)
// before the drive loop gets to stop the robot and re-raise the signal.
//
// Only one RawTerminal may exist at a time (there is one terminal).

#include <termios.h>

#include <csignal>
#include <memory>

#include "common/result.hpp"
#include "common/unique_fd.hpp"

namespace rcss {

/// Raw mode on a terminal fd for the lifetime of the object.
class RawTerminal {
 public:
  /// Saves the settings of `fd` (must be a terminal) and enters raw mode:
  /// no echo, no line buffering, no signal keys (Ctrl-C arrives as a byte),
  /// output processing kept so "\n" still returns the carriage.
  [[nodiscard]] static common::Result<std::unique_ptr<RawTerminal>> enter(int fd);
  ~RawTerminal();
  RawTerminal(const RawTerminal&) = delete;
  RawTerminal& operator=(const RawTerminal&) = delete;
  RawTerminal(RawTerminal&&) = delete;
  RawTerminal& operator=(RawTerminal&&) = delete;

  /// Puts the saved settings back (raw mode off) until reapply().
  void restore() noexcept;
  /// Enters raw mode again (after a suspend / SIGCONT).
  void reapply() noexcept;
  /// The terminal fd.
  [[nodiscard]] int fd() const noexcept { return fd_; }

 private:
  RawTerminal(int fd, const termios& saved) noexcept;
  int fd_;
  termios saved_;
  termios raw_;
};

/// Catches SIGINT, SIGTERM, SIGHUP, SIGQUIT and SIGTSTP for the drive loop:
/// the handler restores the terminal (if a RawTerminal is active) and writes
/// the signal number into a self-pipe the loop polls. Terminating signals
/// are installed with SA_RESETHAND: a second one kills the process at once,
/// should the loop be stuck. The destructor puts the previous handlers back.
class SignalWatch {
 public:
  [[nodiscard]] static common::Result<std::unique_ptr<SignalWatch>> install();
  ~SignalWatch();
  SignalWatch(const SignalWatch&) = delete;
  SignalWatch& operator=(const SignalWatch&) = delete;
  SignalWatch(SignalWatch&&) = delete;
  SignalWatch& operator=(SignalWatch&&) = delete;

  /// The fd to poll for POLLIN when a signal arrived.
  [[nodiscard]] int fd() const noexcept { return read_end_.get(); }
  /// The next signal that arrived, or 0 when none is pending.
  [[nodiscard]] int take() noexcept;

  /// Suspends the process the way the terminal expects after SIGTSTP
  /// (default action, so the shell sees it stopped), and re-arms the handler
  /// once continued. The caller stops the robot and restores the terminal first.
  void suspend_self() noexcept;

 private:
  SignalWatch(common::UniqueFd read_end, common::UniqueFd write_end) noexcept;
  common::UniqueFd read_end_;
  common::UniqueFd write_end_;
  struct sigaction previous_[5] = {};
};

/// Ends the process with `signal` and its default action (exit status as
/// the shell expects from a signal). Restores the default handler first.
[[noreturn]] void reraise(int signal) noexcept;

/// True when `signal` is one SignalWatch treats as "terminate".
[[nodiscard]] bool is_terminating(int signal) noexcept;

}  // namespace rcss

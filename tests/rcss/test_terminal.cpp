// Raw mode on a real pseudo-terminal, restored on every exit path: scope
// exit, a terminating signal (handler restores, then the signal is
// re-raised), and a suspend (SIGTSTP: restored while stopped, raw again
// after SIGCONT).
#include <fcntl.h>
#include <poll.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <csignal>
#include <cstdlib>

#include "rcss/terminal.hpp"
#include "common/unique_fd.hpp"

namespace {

using common::UniqueFd;

struct Pty {
  UniqueFd master;
  UniqueFd slave;
};

// O_NOCTTY on both ends: the pty must not become the test's controlling
// terminal (then a child in its own process group would get SIGTTOU).
Pty open_pty() {
  UniqueFd master(::posix_openpt(O_RDWR | O_NOCTTY));
  EXPECT_TRUE(master.valid());
  EXPECT_EQ(::grantpt(master.get()), 0);
  EXPECT_EQ(::unlockpt(master.get()), 0);
  const char* name = ::ptsname(master.get());
  EXPECT_NE(name, nullptr);
  UniqueFd slave(::open(name, O_RDWR | O_NOCTTY));
  EXPECT_TRUE(slave.valid());
  return Pty{std::move(master), std::move(slave)};
}

bool is_raw(int fd) {
  termios t{};
  EXPECT_EQ(::tcgetattr(fd, &t), 0);
  return (t.c_lflag & (ICANON | ECHO | ISIG)) == 0;
}

bool is_cooked(int fd) {
  termios t{};
  EXPECT_EQ(::tcgetattr(fd, &t), 0);
  return (t.c_lflag & (ICANON | ECHO | ISIG)) == (ICANON | ECHO | ISIG);
}

// Blocks until the child writes one byte (or exits).
char wait_byte(int fd) {
  char c = 0;
  return ::read(fd, &c, 1) == 1 ? c : '\0';
}

TEST(RawTerminal, EntersAndRestoresOnScopeExit) {
  Pty pty = open_pty();
  ASSERT_TRUE(is_cooked(pty.slave.get()));
  {
    auto term = rcss::RawTerminal::enter(pty.slave.get());
    ASSERT_TRUE(term.ok()) << term.error().message;
    EXPECT_TRUE(is_raw(pty.slave.get()));
  }
  EXPECT_TRUE(is_cooked(pty.slave.get()));
}

TEST(RawTerminal, RefusesSomethingThatIsNotATerminal) {
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  UniqueFd a(fds[0]);
  UniqueFd b(fds[1]);
  auto term = rcss::RawTerminal::enter(a.get());
  ASSERT_FALSE(term.ok());
  EXPECT_NE(term.error().message.find("terminal"), std::string::npos);
}

TEST(RawTerminal, OnlyOneAtATime) {
  Pty pty = open_pty();
  auto first = rcss::RawTerminal::enter(pty.slave.get());
  ASSERT_TRUE(first.ok());
  auto second = rcss::RawTerminal::enter(pty.slave.get());
  EXPECT_FALSE(second.ok());
}

// The child puts the pty in raw mode, installs the signal watch, tells the
// parent it is ready, and waits for a signal the way the drive loop does.
[[noreturn]] void child_main(int slave, int ready_fd, bool handle_suspend) {
  // Own process group: a stop signal to an orphaned group would be discarded.
  ::setpgid(0, 0);
  auto term = rcss::RawTerminal::enter(slave);
  auto watch = rcss::SignalWatch::install();
  if (!term.ok() || !watch.ok()) ::_exit(90);
  [[maybe_unused]] ssize_t n = ::write(ready_fd, "r", 1);
  for (;;) {
    pollfd p{(*watch)->fd(), POLLIN, 0};
    (void)::poll(&p, 1, -1);  // as the drive loop waits (no pause() race)
    const int sig = (*watch)->take();
    if (sig == 0) continue;
    if (sig == SIGTSTP && handle_suspend) {
      (*term)->restore();
      (*watch)->suspend_self();
      (*term)->reapply();
      n = ::write(ready_fd, "c", 1);
      continue;
    }
    // Deliberately no RAII unwinding here: the terminal must already be
    // restored by the handler when the signal is re-raised.
    rcss::reraise(sig);
  }
}

class TerminatingSignal : public ::testing::TestWithParam<int> {};

TEST_P(TerminatingSignal, RestoresTheTerminalAndReRaises) {
  Pty pty = open_pty();
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  UniqueFd ready_read(ready[0]);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) child_main(pty.slave.get(), ready[1], false);
  ::close(ready[1]);
  ASSERT_EQ(wait_byte(ready_read.get()), 'r');
  EXPECT_TRUE(is_raw(pty.slave.get()));
  ASSERT_EQ(::kill(pid, GetParam()), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status)) << "status " << status;
  EXPECT_EQ(WTERMSIG(status), GetParam());
  EXPECT_TRUE(is_cooked(pty.slave.get()));
}

INSTANTIATE_TEST_SUITE_P(Signals, TerminatingSignal, ::testing::Values(SIGINT, SIGTERM, SIGHUP, SIGQUIT));

TEST(SignalWatch, SuspendRestoresThenRawAgainAfterContinue) {
  Pty pty = open_pty();
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  UniqueFd ready_read(ready[0]);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) child_main(pty.slave.get(), ready[1], true);
  ::close(ready[1]);
  ASSERT_EQ(wait_byte(ready_read.get()), 'r');
  ASSERT_TRUE(is_raw(pty.slave.get()));

  ASSERT_EQ(::kill(pid, SIGTSTP), 0);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, WUNTRACED), pid);
  ASSERT_TRUE(WIFSTOPPED(status));
  EXPECT_TRUE(is_cooked(pty.slave.get()));  // the shell gets a sane terminal back

  ASSERT_EQ(::kill(pid, SIGCONT), 0);
  ASSERT_EQ(wait_byte(ready_read.get()), 'c');
  EXPECT_TRUE(is_raw(pty.slave.get()));

  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGTERM);
  EXPECT_TRUE(is_cooked(pty.slave.get()));
}

}  // namespace

namespace {

TEST(RawTerminal, RestoredWhenTheProcessCallsExit) {
  Pty pty = open_pty();
  int ready[2];
  ASSERT_EQ(::pipe(ready), 0);
  UniqueFd ready_read(ready[0]);
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    auto term = rcss::RawTerminal::enter(pty.slave.get());
    if (!term.ok()) ::_exit(90);
    [[maybe_unused]] ssize_t n = ::write(ready[1], "r", 1);
    std::exit(3);  // no destructors of locals run: the atexit hook restores
  }
  ::close(ready[1]);
  ASSERT_EQ(wait_byte(ready_read.get()), 'r');
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 3);
  EXPECT_TRUE(is_cooked(pty.slave.get()));
}

}  // namespace

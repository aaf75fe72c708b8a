// Crash safety: a real child process (store_crash_writer) records samples
// and is killed with SIGKILL at random moments, several times over the same
// file. After every kill the database must pass PRAGMA integrity_check, hold
// a contiguous prefix of intact rows for the killed session, keep everything
// the writer had reported committed, and lose at most about one second.

#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <random>
#include <sstream>

#include "store/reader.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;

struct Progress {
  std::int64_t offered = -1;    // newest tick offered, per the last complete line
  std::int64_t committed = -1;  // newest tick committed then
};

// Runs the writer and kills it `kill_after` after it started (or, with
// `after_first_line`, after it first reported progress: a loaded or
// sanitizer build may take long to start), returns what it said.
Progress run_and_kill(const std::string& db, std::chrono::milliseconds kill_after, bool after_first_line) {
  int fds[2];
  EXPECT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], STDOUT_FILENO);
    close(fds[0]);
    close(fds[1]);
    execl(STORE_CRASH_WRITER, STORE_CRASH_WRITER, db.c_str(), static_cast<char*>(nullptr));
    _exit(127);
  }
  close(fds[1]);
  std::string text;
  auto read_some = [&](int timeout_ms) {
    pollfd p{fds[0], POLLIN, 0};
    if (poll(&p, 1, timeout_ms) <= 0) return false;
    char buf[4096];
    const ssize_t n = read(fds[0], buf, sizeof buf);
    if (n <= 0) return false;
    text.append(buf, static_cast<std::size_t>(n));
    return true;
  };
  if (after_first_line) {
    const auto give_up = std::chrono::steady_clock::now() + 30s;
    while (text.find('\n') == std::string::npos && std::chrono::steady_clock::now() < give_up) read_some(100);
  }
  const auto deadline = std::chrono::steady_clock::now() + kill_after;
  while (std::chrono::steady_clock::now() < deadline) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - std::chrono::steady_clock::now());
    read_some(static_cast<int>(std::max<std::int64_t>(left.count(), 1)));
  }
  kill(pid, SIGKILL);
  int status = 0;
  waitpid(pid, &status, 0);
  EXPECT_TRUE(WIFSIGNALED(status)) << "the writer exited by itself (status " << status << ")";
  while (read_some(0)) {
  }
  close(fds[0]);
  Progress p;
  std::istringstream lines(text);
  std::string line;
  while (std::getline(lines, line)) {
    if (lines.eof()) break;  // the last line may be cut by the kill
    long long o = 0;
    long long c = 0;
    if (std::sscanf(line.c_str(), "offered %lld committed %lld", &o, &c) == 2) p = {o, c};
  }
  return p;
}

TEST(StoreCrash, RepeatedKillNineLeavesAConsistentPrefix) {
  obms_test::TempDir dir;
  const std::string db = dir.file("crash.db");
  std::mt19937 rng(std::random_device{}());
  std::uniform_int_distribution<int> around_first_commit_ms(0, 300);
  std::uniform_int_distribution<int> later_ms(400, 900);
  int with_data = 0;
  std::size_t sessions_before = 0;  // sessions in the file before this run
  for (int iteration = 0; iteration < 6; ++iteration) {
    // Iteration 1 is killed while the child is still starting (opening,
    // recovering the WAL), iteration 2 around its first commit, the others
    // at random moments while recording (the first commit is due 0.25 s in).
    const bool early = iteration == 1;
    const int ms = iteration == 0 ? 600 : early ? 30 : iteration == 2 ? around_first_commit_ms(rng) : later_ms(rng);
    const auto kill_after = std::chrono::milliseconds(ms);
    const Progress said = run_and_kill(db, kill_after, !early);
    if (!early) {
      EXPECT_GE(said.offered, 0) << "the writer never reported progress";
    }
    SCOPED_TRACE("iteration " + std::to_string(iteration) + ", killed after " + std::to_string(kill_after.count()) +
                 " ms, child said offered " + std::to_string(said.offered) + " committed " +
                 std::to_string(said.committed));

    auto reader = store::Reader::open(db);
    if (!reader.ok() && said.offered < 0) continue;  // killed before the file existed
    ASSERT_TRUE(reader.ok()) << reader.error().message;
    auto findings = reader->integrity_check();
    ASSERT_TRUE(findings.ok()) << findings.error().message;
    ASSERT_TRUE(findings->empty()) << findings->front();

    auto sessions = reader->sessions();
    ASSERT_TRUE(sessions.ok()) << sessions.error().message;
    ASSERT_GE(sessions->size(), sessions_before);
    if (sessions->size() == sessions_before) {
      // Killed before the session row was committed: then nothing can have
      // been reported committed either.
      EXPECT_LT(said.committed, 0);
      continue;
    }
    ASSERT_EQ(sessions->size(), sessions_before + 1);
    sessions_before = sessions->size();
    const store::SessionInfo& s = sessions->back();
    EXPECT_FALSE(s.end_utc.has_value());  // it never ended cleanly
    if (s.sample_count > 0) {
      EXPECT_EQ(s.first_tick, 0u);
      EXPECT_EQ(*s.last_tick + 1, s.sample_count) << "the samples are not a contiguous prefix";
    }
    auto cursor = reader->samples(s.id);
    ASSERT_TRUE(cursor.ok());
    store::Sample got;
    std::uint64_t tick = 0;
    for (;; ++tick) {
      auto more = cursor->next(got);
      ASSERT_TRUE(more.ok()) << more.error().message;
      if (!*more) break;
      ASSERT_EQ(store_test::sample_difference(got, store_test::make_sample(tick)), "") << "torn row at tick " << tick;
    }
    const std::int64_t present_last = static_cast<std::int64_t>(tick) - 1;
    EXPECT_GE(present_last, said.committed) << "samples reported committed were lost";
    if (said.offered >= 0) {
      // Ticks are 1 ms apart: what was offered but is missing, in seconds.
      const double lost_s = static_cast<double>(said.offered - present_last) * 1e-3;
      EXPECT_LE(lost_s, 1.0) << "lost " << lost_s << " s of samples";
      RecordProperty("lost_ms_" + std::to_string(iteration), std::to_string(lost_s * 1e3));
    }
    ++with_data;
  }
  EXPECT_GE(with_data, 4) << "every iteration killed after the first commit must have recorded";
}

}  // namespace

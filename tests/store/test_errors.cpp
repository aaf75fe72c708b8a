// A database that is locked, read-only, full or corrupt gives a clear error
// naming the file; failures in the middle of a session are counted and
// readable, offer() keeps returning at once, and writing resumes when the
// cause goes away.

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <fstream>
#include <vector>

#include "store/reader.hpp"
#include "store/store.hpp"
#include "support.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using namespace std::chrono_literals;
using store_test::make_sample;
using obms_test::TempDir;

void expect_names_file(const common::Error& e, const std::string& path) {
  EXPECT_NE(e.message.find(path), std::string::npos) << e.message;
}

TEST(StoreErrors, LockedDatabaseIsRefusedAtOpen) {
  TempDir dir;
  const std::string path = dir.file("locked.db");
  { ASSERT_TRUE(store::Store::open(path).ok()); }
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->exec("BEGIN IMMEDIATE", "lock").ok());
  store::StoreOptions opt;
  opt.busy_timeout_ms = 50;
  auto s = store::Store::open(path, opt);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, "db_locked");
  expect_names_file(s.error(), path);
  EXPECT_NE(s.error().message.find("lock"), std::string::npos);
}

// With retries switched off the first lock failure is reported at once
// (the behaviour before issue 15, still available as retry_attempts = 0).
TEST(StoreErrors, LockTakenMidSessionWithoutRetriesIsReportedAndWritingResumes) {
  TempDir dir;
  const std::string path = dir.file("midlock.db");
  store::StoreOptions opt;
  opt.busy_timeout_ms = 20;
  opt.retry_attempts = 0;
  auto s = store::Store::open(path, opt);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->start_session({}).ok());
  ASSERT_TRUE((*s)->flush().ok());
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->exec("BEGIN IMMEDIATE", "lock").ok());
  for (std::uint64_t tick = 0; tick < 100; ++tick) EXPECT_TRUE((*s)->offer(make_sample(tick)));
  auto failed = (*s)->flush();
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.error().code, "db_locked");
  expect_names_file(failed.error(), path);
  auto st = (*s)->stats();
  EXPECT_FALSE(st.writing_ok);
  EXPECT_EQ(st.write_failed, 100u);
  EXPECT_GE(st.failed_commits, 1u);
  EXPECT_EQ(st.batch_retries, 0u);
  ASSERT_TRUE((*s)->last_error().has_value());
  ASSERT_TRUE(other->exec("COMMIT", "unlock").ok());
  for (std::uint64_t tick = 100; tick < 150; ++tick) EXPECT_TRUE((*s)->offer(make_sample(tick)));
  ASSERT_TRUE((*s)->flush().ok());
  st = (*s)->stats();
  EXPECT_TRUE(st.writing_ok);
  EXPECT_EQ(st.committed, 50u);
  EXPECT_EQ(st.last_committed_tick, 149u);
  EXPECT_TRUE((*s)->last_error().has_value());  // kept for the log after recovery
}

// Issue 15: another connection holds the write lock (BEGIN EXCLUSIVE) while
// a session starts, samples arrive and an event is logged. The writer's batch
// fails on the lock, is rolled back and replayed; the lock is released during
// the second wait (the injected sleep does it, so nothing depends on timing).
// Everything lands: the session row with its modes, every sample bit for
// bit, the event; nothing is counted lost and no fault is reported.
TEST(StoreErrors, BatchFailedOnALockIsRetriedAndLandsWhenTheLockIsReleased) {
  TempDir dir;
  const std::string path = dir.file("retry.db");
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
  ASSERT_TRUE(other.ok());
  std::vector<std::chrono::milliseconds> waits;  // written by the writer thread, read after flush()
  store::StoreOptions opt;
  opt.busy_timeout_ms = 0;  // no wait inside SQLite: the lock fails at once, the retry loop waits
  opt.retry_attempts = 4;
  opt.retry_initial_backoff_ms = 10;
  opt.retry_max_backoff_ms = 1000;
  opt.retry_sleep = [&](std::chrono::milliseconds wait) {
    waits.push_back(wait);
    if (waits.size() == 2) {
      EXPECT_TRUE(other->exec("COMMIT", "unlock").ok());
    }
  };
  auto s = store::Store::open(path, opt);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_TRUE((*s)->flush().ok());  // the writer is idle, outside any transaction
  ASSERT_TRUE(other->exec("BEGIN EXCLUSIVE", "lock").ok());
  auto id = (*s)->start_session({});
  ASSERT_TRUE(id.ok());
  constexpr std::uint64_t kCount = 200;  // ticks 0-99 teleop, 100-199 autonomous
  for (std::uint64_t tick = 0; tick < kCount; ++tick) EXPECT_TRUE((*s)->offer(make_sample(tick)));
  EXPECT_TRUE((*s)->log_event({"note", 1s, 5u, R"({"text": "written through a lock"})"}));
  auto flushed = (*s)->flush();
  ASSERT_TRUE(flushed.ok()) << flushed.error().message;

  const auto st = (*s)->stats();
  EXPECT_TRUE(st.writing_ok);
  EXPECT_EQ(st.committed, kCount);
  EXPECT_EQ(st.write_failed, 0u);
  EXPECT_EQ(st.failed_commits, 0u);
  EXPECT_EQ(st.batch_retries, 2u);
  EXPECT_EQ(st.last_committed_tick, kCount - 1);
  EXPECT_FALSE((*s)->last_error().has_value());
  ASSERT_EQ(waits.size(), 2u);
  EXPECT_EQ(waits[0], 10ms);
  EXPECT_EQ(waits[1], 20ms);  // doubled
  s = common::Error{};

  auto r = store::Reader::open(path);
  ASSERT_TRUE(r.ok());
  auto session = r->session(*id);
  ASSERT_TRUE(session.ok()) << session.error().message;
  EXPECT_EQ(session->modes_seen, (std::vector<std::string>{"teleop", "autonomous"}));
  auto cursor = r->samples(*id);
  ASSERT_TRUE(cursor.ok());
  store::Sample got;
  for (std::uint64_t tick = 0; tick < kCount; ++tick) {
    auto more = cursor->next(got);
    ASSERT_TRUE(more.ok()) << more.error().message;
    ASSERT_TRUE(*more) << "missing tick " << tick;
    ASSERT_EQ(store_test::sample_difference(got, make_sample(tick)), "") << "tick " << tick;
  }
  auto end = cursor->next(got);
  ASSERT_TRUE(end.ok());
  EXPECT_FALSE(*end);
  auto events = r->events(*id);
  ASSERT_TRUE(events.ok());
  const auto note = std::find_if(events->begin(), events->end(), [](const auto& e) { return e.kind == "note"; });
  EXPECT_NE(note, events->end());
}

// A lock held past every retry: the waits double up to the cap, then the
// batch is given up and the fault reported as without retries (db_locked,
// naming the file, samples counted lost); writing resumes once it is free.
TEST(StoreErrors, LockHeldPastAllRetriesIsReportedAfterTheLastAttempt) {
  TempDir dir;
  const std::string path = dir.file("stuck.db");
  std::vector<std::chrono::milliseconds> waits;
  store::StoreOptions opt;
  opt.busy_timeout_ms = 0;
  opt.retry_attempts = 3;
  opt.retry_initial_backoff_ms = 10;
  opt.retry_max_backoff_ms = 25;
  opt.retry_sleep = [&](std::chrono::milliseconds wait) { waits.push_back(wait); };
  auto s = store::Store::open(path, opt);
  ASSERT_TRUE(s.ok());
  ASSERT_TRUE((*s)->start_session({}).ok());
  ASSERT_TRUE((*s)->flush().ok());
  ASSERT_TRUE(waits.empty());
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->exec("BEGIN EXCLUSIVE", "lock").ok());
  for (std::uint64_t tick = 0; tick < 100; ++tick) EXPECT_TRUE((*s)->offer(make_sample(tick)));
  auto failed = (*s)->flush();
  ASSERT_FALSE(failed.ok());
  EXPECT_EQ(failed.error().code, "db_locked");
  expect_names_file(failed.error(), path);
  auto st = (*s)->stats();
  EXPECT_FALSE(st.writing_ok);
  EXPECT_EQ(st.write_failed, 100u);
  EXPECT_EQ(st.committed, 0u);
  // The writer thread may cut the 100 samples into more than one batch
  // (it commits whatever has arrived; under a sanitizer it starts sooner),
  // and every batch gets the same three retries: waits doubled, capped.
  ASSERT_GE(st.failed_commits, 1u);
  EXPECT_EQ(st.batch_retries, 3u * st.failed_commits);
  std::vector<std::chrono::milliseconds> expected;
  for (std::uint64_t b = 0; b < st.failed_commits; ++b) expected.insert(expected.end(), {10ms, 20ms, 25ms});
  EXPECT_EQ(waits, expected);

  ASSERT_TRUE(other->exec("COMMIT", "unlock").ok());
  for (std::uint64_t tick = 100; tick < 150; ++tick) EXPECT_TRUE((*s)->offer(make_sample(tick)));
  ASSERT_TRUE((*s)->flush().ok());
  st = (*s)->stats();
  EXPECT_TRUE(st.writing_ok);
  EXPECT_EQ(st.committed, 50u);
  EXPECT_EQ(st.last_committed_tick, 149u);
}

// Root ignores file permissions, so when the test runs as root the open is
// done in a child that has dropped to an unprivileged user, as a service
// account would be.
TEST(StoreErrors, ReadOnlyFileIsRefusedWithAClearError) {
  TempDir dir;
  const std::string path = dir.file("ro.db");
  { ASSERT_TRUE(store::Store::open(path).ok()); }
  ASSERT_EQ(chmod(path.c_str(), 0444), 0);
  ASSERT_EQ(chmod(dir.dir().c_str(), 0755), 0);
  int fds[2];
  ASSERT_EQ(pipe(fds), 0);
  const pid_t pid = fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    close(fds[0]);
    if (geteuid() == 0) {
      // The directory must stay reachable for the unprivileged user.
      if (setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
    }
    auto s = store::Store::open(path);
    const std::string report = s.ok() ? std::string("opened") : s.error().code + "|" + s.error().message;
    (void)!write(fds[1], report.data(), report.size());
    _exit(0);
  }
  close(fds[1]);
  std::string report;
  char buf[512];
  ssize_t n = 0;
  while ((n = read(fds[0], buf, sizeof buf)) > 0) report.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << "child failed to drop privileges";
  // A read-only file may fail as "read-only" or, when the WAL index cannot be
  // created beside it, as "cannot open"; both name the file.
  EXPECT_TRUE(report.rfind("db_readonly|", 0) == 0 || report.rfind("db_cantopen|", 0) == 0) << report;
  EXPECT_NE(report.find(path), std::string::npos) << report;
}

TEST(StoreErrors, FullDatabaseIsReportedAndNeverCrashes) {
  TempDir dir;
  const std::string path = dir.file("full.db");
  store::StoreOptions opt;
  opt.max_page_count = 40;  // a 160 KiB cap at 4 KiB pages
  auto s = store::Store::open(path, opt);
  ASSERT_TRUE(s.ok()) << s.error().message;
  ASSERT_TRUE((*s)->start_session({}).ok());
  std::uint64_t tick = 0;
  for (; tick < 5000; ++tick) {
    EXPECT_TRUE((*s)->offer(make_sample(tick)) || (*s)->stats().dropped_full > 0);
    if (tick % 1000 == 999) (void)(*s)->flush();
  }
  // The writer thread makes its batches as samples come, so after a large
  // batch failed a smaller one may still fit in the pages the rollback
  // freed, and the last flush may succeed (seen under load). A full file
  // must refuse the next ones: write until a flush fails, then look.
  auto r = (*s)->flush();
  for (int round = 0; r.ok() && round < 200; ++round) {
    for (int i = 0; i < 50; ++i) (void)(*s)->offer(make_sample(tick++));
    r = (*s)->flush();
  }
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "db_full");
  expect_names_file(r.error(), path);
  const auto st = (*s)->stats();
  EXPECT_FALSE(st.writing_ok);
  EXPECT_GT(st.write_failed, 0u);
  EXPECT_EQ(st.batch_retries, 0u);  // a full disk does not go away by waiting: no retry
  EXPECT_EQ(st.committed + st.write_failed, st.offered);
  s = common::Error{};  // destroying the store with a full file must be clean
  auto reader = store::Reader::open(path);
  ASSERT_TRUE(reader.ok());
  auto findings = reader->integrity_check();
  ASSERT_TRUE(findings.ok());
  EXPECT_TRUE(findings->empty());
}

TEST(StoreErrors, GarbageFileIsReportedAsCorrupt) {
  TempDir dir;
  const std::string path = dir.file("garbage.db");
  {
    std::ofstream f(path, std::ios::binary);
    for (int i = 0; i < 8192; ++i) f.put(static_cast<char>((i * 131 + 7) % 251));
  }
  auto s = store::Store::open(path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.error().code, "db_corrupt");
  expect_names_file(s.error(), path);
  EXPECT_NE(s.error().message.find("not a database"), std::string::npos) << s.error().message;
  auto r = store::Reader::open(path);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "db_corrupt");
}

TEST(StoreErrors, DamagedPagesAreFoundByTheIntegrityCheck) {
  TempDir dir;
  const std::string path = dir.file("damaged.db");
  {
    auto s = store::Store::open(path);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE((*s)->start_session({}).ok());
    for (std::uint64_t tick = 0; tick < 2000; ++tick) {
      while (!(*s)->offer(make_sample(tick))) std::this_thread::yield();
    }
  }
  // Checkpointed and closed: the samples are in the main file. Overwrite
  // the middle pages with garbage.
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    f.seekp(4096 * 6);
    for (int i = 0; i < 4096 * 4; ++i) f.put(static_cast<char>((i * 37 + 11) % 256));
  }
  auto reader = store::Reader::open(path);
  ASSERT_TRUE(reader.ok()) << reader.error().message;
  auto findings = reader->integrity_check();
  if (findings.ok()) {
    EXPECT_FALSE(findings->empty());
  } else {
    EXPECT_EQ(findings.error().code, "db_corrupt");
    expect_names_file(findings.error(), path);
  }
}

}  // namespace

// A database obms cannot use stops the real obms binary at start-up, before
// the robot is activated, with one line naming the file and the problem
// (PROTOCOL.md section 11.4).

#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <fstream>
#include <thread>

#include "store/sqlite.hpp"
#include "store/store.hpp"
#include "tests/obms_store/fixture.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

using obms_test::TempDir;

struct ObmsRun {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

// Runs obms with `db` (sim backend, lock-step clock, an ephemeral port);
// as an unprivileged user when `drop_privileges` (root ignores file modes).
ObmsRun run_obms(const std::string& db, bool drop_privileges = false) {
  const std::string bin = std::string(OBMS_BINARY_DIR) + "/bin/obms";
  const std::string world = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";
  int fds[2];
  if (pipe(fds) != 0) return {};
  const pid_t pid = fork();
  if (pid == 0) {
    dup2(fds[1], 1);
    dup2(fds[1], 2);
    close(fds[0]);
    close(fds[1]);
    if (drop_privileges && geteuid() == 0 && (setgid(65534) != 0 || setuid(65534) != 0)) _exit(99);
    execl(bin.c_str(), bin.c_str(), "--hal", "sim", "--world", world.c_str(), "--clock", "lockstep", "--listen",
          "127.0.0.1:0", "--db", db.c_str(), static_cast<char*>(nullptr));
    _exit(98);
  }
  close(fds[1]);
  ObmsRun run;
  char buf[4096];
  ssize_t n = 0;
  // obms that wrongly started would serve forever: it is killed after 20 s.
  std::thread killer([pid] {
    for (int i = 0; i < 200; ++i) {
      if (kill(pid, 0) != 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    kill(pid, SIGKILL);
  });
  while ((n = read(fds[0], buf, sizeof buf)) > 0) run.output.append(buf, static_cast<std::size_t>(n));
  close(fds[0]);
  int status = 0;
  waitpid(pid, &status, 0);
  killer.join();
  run.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return run;
}

void expect_clear_refusal(const ObmsRun& r, const std::string& path, const std::string& code) {
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << r.output;
  EXPECT_NE(r.output.find(code), std::string::npos) << r.output;
  EXPECT_EQ(r.output.find("serving"), std::string::npos) << "obms served with a bad database:\n" << r.output;
}

TEST(ObmsBadDatabase, CorruptFileIsRefusedAtStartUp) {
  TempDir dir;
  const std::string path = dir.file("corrupt.db");
  std::ofstream(path) << std::string(8192, 'x') << "this is not an SQLite database";
  expect_clear_refusal(run_obms(path), path, "db_corrupt");
}

TEST(ObmsBadDatabase, NewerSchemaVersionIsRefusedAtStartUp) {
  TempDir dir;
  const std::string path = dir.file("future.db");
  {
    auto db = store::sql::Connection::open(path, store::sql::OpenMode::read_write_create, 100);
    ASSERT_TRUE(db.ok());
    ASSERT_TRUE(db->exec("CREATE TABLE sessions (id INTEGER); PRAGMA user_version = 99", "seed").ok());
  }
  expect_clear_refusal(run_obms(path), path, "db_version");
}

TEST(ObmsBadDatabase, DatabaseLockedByAnotherProcessIsRefusedAtStartUp) {
  TempDir dir;
  const std::string path = dir.file("locked.db");
  { ASSERT_TRUE(store::Store::open(path).ok()); }
  auto other = store::sql::Connection::open(path, store::sql::OpenMode::read_write, 100);
  ASSERT_TRUE(other.ok());
  ASSERT_TRUE(other->exec("BEGIN EXCLUSIVE", "lock").ok());
  expect_clear_refusal(run_obms(path), path, "db_locked");
}

TEST(ObmsBadDatabase, ReadOnlyDatabaseIsRefusedAtStartUp) {
  TempDir dir;
  const std::string path = dir.file("ro.db");
  { ASSERT_TRUE(store::Store::open(path).ok()); }
  ASSERT_EQ(chmod(path.c_str(), 0444), 0);
  ASSERT_EQ(chmod(dir.dir().c_str(), 0755), 0);
  const ObmsRun r = run_obms(path, /*drop_privileges=*/true);
  ASSERT_NE(r.exit_code, 99) << "could not drop privileges";
  EXPECT_EQ(r.exit_code, 2) << r.output;
  EXPECT_NE(r.output.find(path), std::string::npos) << r.output;
  // Read-only, or cannot open when the WAL index cannot be made beside it.
  EXPECT_TRUE(r.output.find("db_readonly") != std::string::npos || r.output.find("db_cantopen") != std::string::npos)
      << r.output;
  EXPECT_EQ(r.output.find("serving"), std::string::npos) << r.output;
}

}  // namespace

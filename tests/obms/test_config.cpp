// obms/config: every table of obms.toml is read by common::TomlTable, so an
// unknown key anywhere is refused naming the file, the table and the key.
#include <gtest/gtest.h>

#include <string>

#include "obms/config.hpp"

namespace obms {
namespace {

std::string error_of(const std::string& text) {
  auto r = parse_config(text, "obms.toml");
  EXPECT_FALSE(r) << "accepted: " << text;
  if (r) return {};
  EXPECT_EQ(r.error().code, "bad_config");
  return r.error().message;
}

TEST(ObmsConfig, UnknownKeyInEachTableNamesFileTableAndKey) {
  EXPECT_EQ(error_of("[server]\nlisen = \"127.0.0.1:7411\"\n").rfind("obms.toml: [server] unknown key 'lisen' (known: listen, ",
                                                                  0),
            0u);
  EXPECT_EQ(error_of("[store]\ndatabase = \"x.db\"\n"),
            "obms.toml: [store] unknown key 'database' (known: db, auto_session, max_page_count, "
            "retry_attempts, retry_initial_backoff_ms, retry_max_backoff_ms)");
  EXPECT_EQ(error_of("[log]\nlevl = \"debug\"\n"), "obms.toml: [log] unknown key 'levl' (known: level)");
  EXPECT_EQ(error_of("[hal]\nbackned = \"sim\"\n").rfind("obms.toml: [hal] unknown key 'backned'", 0), 0u);
  EXPECT_EQ(error_of("[servr]\n").rfind("obms.toml: unknown key 'servr' (known: server, ", 0), 0u);
}

TEST(ObmsConfig, UnknownKeyInTheHalRobotTableIsRefused) {
  EXPECT_EQ(error_of("[hal.robot]\nwheel_radius = 0.1\n").rfind("obms.toml: [hal.robot] unknown key 'wheel_radius'", 0),
            0u);
  EXPECT_EQ(error_of("[hal.robot]\n[[hal.robot.sonars]]\nangle_deg = 0\nrange_m = 2\n")
                .rfind("obms.toml: [hal.robot.sonars[0]] unknown key 'range_m'", 0),
            0u);
}

// Issue 12: a typo under [hal.boards.*] used to be ignored and the board ran
// on a default (here the baud rate); it is refused at load time, even when
// the backend is not the boards one.
TEST(ObmsConfig, UnknownKeyInABoardTableIsRefusedAtLoad) {
  const std::string mcm = "[hal.boards.mcm]\nkind = \"serial_mcm\"\ndevice = \"/dev/ttyUSB0\"\n";
  EXPECT_EQ(error_of("[hal]\nbackend = \"serial\"\n" + mcm + "buad = 9600\n")
                .rfind("obms.toml: [hal.boards.mcm] unknown key 'buad' (known: kind, device, baud, ", 0),
            0u);
  EXPECT_EQ(error_of(mcm + "[hal.boards.mcm.pid]\nkp = 0.1\nkpp = 1\n"),
            "obms.toml: [hal.boards.mcm.pid] unknown key 'kpp' (known: kp, ki, kd)");
  EXPECT_EQ(error_of(mcm + "baud = 12345\n").rfind("obms.toml: hal.boards.mcm.baud: 12345 is not supported", 0), 0u);
  auto good = parse_config("[hal]\nbackend = \"serial\"\n" + mcm, "obms.toml");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_NE(good->hal.boards.get("mcm"), nullptr);
}

TEST(ObmsConfig, WrongTypesAndRangesNameTheDottedKey) {
  EXPECT_EQ(error_of("[control]\nrate_hz = \"fast\"\n"), "obms.toml: control.rate_hz: expected a number, got a string");
  EXPECT_EQ(error_of("[store]\nmax_page_count = -1\n"),
            "obms.toml: store.max_page_count: expected an integer in 0..9223372036854775807, got -1");
  EXPECT_EQ(error_of("[server]\nmax_clients = -3\n").rfind("obms.toml: server.max_clients: expected an integer in 0..", 0),
            0u);
  EXPECT_EQ(error_of("log = 3\n"), "obms.toml: log: expected a table, got an integer");
}

// Issue 15: the store's lock retries come from [store], bounded.
TEST(ObmsConfig, StoreRetryKeysAreReadAndBounded) {
  auto good = parse_config("[store]\nretry_attempts = 2\nretry_initial_backoff_ms = 5\nretry_max_backoff_ms = 50\n",
                           "obms.toml");
  ASSERT_TRUE(good) << good.error().message;
  EXPECT_EQ(good->store.retry_attempts, 2);
  EXPECT_EQ(good->store.retry_initial_backoff_ms, 5);
  EXPECT_EQ(good->store.retry_max_backoff_ms, 50);
  EXPECT_EQ(error_of("[store]\nretry_attempts = 100\n"),
            "obms.toml: store.retry_attempts: expected an integer in 0..20, got 100");
  EXPECT_EQ(error_of("[store]\nretry_initial_backoff_ms = 500\nretry_max_backoff_ms = 100\n")
                .find("retry_max_backoff_ms"),
            std::string("obms.toml: store.").size());
}

}  // namespace
}  // namespace obms

#pragma once
// An in-process obms recording into a real SQLite file (the real Daemon,
// Store, TCP server on an ephemeral loopback port), for tests through the
// protocol with proto::Client.

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>
#include <memory>
#include <stdexcept>
#include <thread>

#include "obms/backends.hpp"
#include "obms/daemon.hpp"
#include "store/store.hpp"
#include "proto/client.hpp"
#include "tests/support/temp_dir.hpp"

namespace obms_store_test {

/// Sim backend (corridor), lock-step clock paused without a stepper, models in `dir`.
inline obms::Config sim_config(const obms_test::TempDir& dir, std::uint64_t seed = 7) {
  obms::Config c;
  c.server.listen_port = 0;
  c.hal.backend = "sim";
  c.hal.world = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";
  c.hal.seed = seed;
  c.control.clock = obms::ClockKind::lockstep;
  c.control.lockstep_free_run = obms::FreeRun::pause;
  c.model.dir = dir.file("models");
  c.store.db = dir.file("obms.db");
  return c;
}

/// obms with a database (or without one when config.store.db is empty).
class RecordingDaemon {
 public:
  explicit RecordingDaemon(obms::Config config) {
    if (!config.store.db.empty()) {
      store::StoreOptions o;
      o.max_page_count = config.store.max_page_count;
      o.retry_attempts = config.store.retry_attempts;
      o.retry_initial_backoff_ms = config.store.retry_initial_backoff_ms;
      o.retry_max_backoff_ms = config.store.retry_max_backoff_ms;
      auto s = store::Store::open(config.store.db, o);
      if (!s) throw std::runtime_error(s.error().message);
      store_ = std::move(*s);
    }
    db_ = config.store.db;
    auto backend = obms::make_backend(config);
    if (!backend) throw std::runtime_error(backend.error().message);
    daemon_ = std::make_unique<obms::Daemon>(std::move(config), std::move(*backend), store_.get());
    if (store_) daemon_->attach_store(*store_, "{}");
    auto r = daemon_->start();
    if (!r) throw std::runtime_error(r.error().message);
    thread_ = std::thread([this] { daemon_->run(false); });
  }
  ~RecordingDaemon() {
    daemon_->request_shutdown("test end");
    thread_.join();
    daemon_.reset();
    store_.reset();
  }
  RecordingDaemon(const RecordingDaemon&) = delete;
  RecordingDaemon& operator=(const RecordingDaemon&) = delete;

  [[nodiscard]] const std::string& db() const noexcept { return db_; }
  [[nodiscard]] store::Store& store() { return *store_; }

  std::unique_ptr<proto::Client> connect(proto::Role role, std::string name) const {
    proto::ClientOptions o;
    o.port = daemon_->port();
    o.role = role;
    o.name = std::move(name);
    o.timeout = std::chrono::milliseconds(10000);
    auto c = proto::Client::connect(o);
    if (!c) throw std::runtime_error(c.error().message);
    return std::move(*c);
  }

 private:
  std::unique_ptr<store::Store> store_;
  std::string db_;
  std::unique_ptr<obms::Daemon> daemon_;
  std::thread thread_;
};

}  // namespace obms_store_test

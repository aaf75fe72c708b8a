#pragma once
// An in-process obms (the real Daemon: TCP server on an ephemeral loopback
// port, control thread, supervisor) for integration tests through the real
// protocol with proto::Client.

// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <gtest/gtest.h>

#include <memory>
#include <thread>

#include "obms/backends.hpp"
#include "obms/daemon.hpp"
#include "proto/client.hpp"

namespace obms::testing {

class RunningDaemon {
 public:
  /// `modes`: the registry main would build (built-ins unless a test adds its own).
  explicit RunningDaemon(Config config, ModeRegistry modes = ModeRegistry::with_builtins()) {
    auto backend = make_backend(config);
    if (!backend) throw std::runtime_error(backend.error().message);
    daemon_ = std::make_unique<Daemon>(std::move(config), std::move(*backend), nullptr, std::move(modes));
    auto r = daemon_->start();
    if (!r) throw std::runtime_error(r.error().message);
    port_ = daemon_->port();
    thread_ = std::thread([this] { daemon_->run(false); });
  }
  ~RunningDaemon() {
    daemon_->request_shutdown("test end");
    thread_.join();
  }
  RunningDaemon(const RunningDaemon&) = delete;
  RunningDaemon& operator=(const RunningDaemon&) = delete;

  [[nodiscard]] std::uint16_t port() const { return port_; }

  common::Result<std::unique_ptr<proto::Client>> connect(proto::Role role, std::string name = "test",
                                                         std::string token = {}, bool takeover = false) const {
    proto::ClientOptions o;
    o.port = port_;
    o.role = role;
    o.name = std::move(name);
    o.token = std::move(token);
    o.takeover = takeover;
    o.timeout = std::chrono::milliseconds(5000);
    return proto::Client::connect(o);
  }

 private:
  std::unique_ptr<Daemon> daemon_;
  std::uint16_t port_ = 0;
  std::thread thread_;
};

/// A config for the fake backend on an ephemeral loopback port.
inline Config fake_config() {
  Config c;
  c.server.listen_port = 0;
  c.hal.backend = "fake";
  c.model.dir = ::testing::TempDir() + "/obms-models";
  return c;
}

/// A config for the sim backend (corridor world) with the lock-step clock.
inline Config sim_lockstep_config(std::uint64_t seed) {
  Config c = fake_config();
  c.hal.backend = "sim";
  c.hal.world = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";
  c.hal.seed = seed;
  c.control.clock = ClockKind::lockstep;
  c.control.lockstep_free_run = FreeRun::pause;
  return c;
}

}  // namespace obms::testing

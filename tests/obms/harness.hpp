#pragma once
// A supervisor on a FakeRobot and a SimClock, driven tick by tick: the unit
// test fixture for the management level's safety rules.

#include <cmath>
#include <memory>

#include "common/clock.hpp"
#include "hal/fake/fake_robot.hpp"
#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/learner.hpp"
#include "obms/modes/registry.hpp"
#include "obms/net/reply_encoder.hpp"
#include "obms/net/request_decoder.hpp"
#include "obms/control/supervisor.hpp"

namespace obms::testing {

struct Harness {
  /// `sink` (optional) receives every tick's sample, as the store would.
  explicit Harness(Config c = {}, store::SampleSink* sink = nullptr) : config(std::move(c)) {
    registry = ModeRegistry::with_builtins();
    learner = std::make_unique<Learner>(robot.description(), config.learning, config.safety.max_wheel_speed_rad_s);
    supervisor = std::make_unique<Supervisor>(robot, nullptr, clock, board, config, registry, *learner, sink);
    auto r = supervisor->start();
    started = r.ok();
  }

  /// Advances one control period and runs a tick (requests first).
  void tick() {
    clock.advance(common::from_seconds(1.0 / config.control.rate_hz));
    supervisor->process_requests();
    supervisor->tick();
  }
  void ticks(int n) {
    for (int i = 0; i < n; ++i) tick();
  }
  /// Executes a loop request from `client` and returns the reply message.
  /// The body goes through the io thread's decoder first, as over TCP.
  proto::Json request(std::uint64_t client, std::string type, proto::Json body = proto::Json::object()) {
    const std::uint64_t id = next_id++;
    body["type"] = type;
    auto command = decode_command(type, body, DecodeContext{"test"});
    if (!command) return proto::make_error(id, command.error().code, command.error().message);
    LoopRequest r;
    r.client_id = client;
    r.lease_holder = board.lease().second == client;
    r.id = id;
    r.command = std::move(*command);
    board.push_request(std::move(r));
    supervisor->process_requests();
    auto replies = board.take_replies();
    if (replies.empty()) return proto::Json();
    // Encoded as the io thread does (obms/net/reply_encoder.hpp).
    return encode_reply(replies.back(), reply_context_for(config)).value_or(proto::Json());
  }
  /// Posts a drive command as the io thread does; what the blackboard made of it.
  DriveVerdict post(std::uint64_t client, std::uint64_t seq, double l, double r) {
    const double eps = config.safety.neutral_rad_s;
    return board.post_drive(client, seq, hal::WheelCommand{l, r}, clock.now(),
                            std::fabs(l) <= eps && std::fabs(r) <= eps);
  }
  /// True when the command was accepted.
  bool drive(std::uint64_t client, std::uint64_t seq, double l, double r) {
    return post(client, seq, l, r) == DriveVerdict::accepted;
  }
  [[nodiscard]] hal::WheelCommand last() const { return robot.last_command(); }

  Config config;
  hal::FakeRobot robot;
  common::SimClock clock;
  Blackboard board;
  ModeRegistry registry;
  std::unique_ptr<Learner> learner;
  std::unique_ptr<Supervisor> supervisor;
  std::uint64_t next_id = 1;
  bool started = false;
};

}  // namespace obms::testing

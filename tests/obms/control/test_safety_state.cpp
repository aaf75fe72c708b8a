// Issue 26: the typed safety state and mode flags in the Snapshot (filled by
// the supervisor), and the one neutral-latch rule the operator gate and the
// blackboard share.
#include <gtest/gtest.h>

#include "obms/control/mode_machine.hpp"
#include "obms/control/operator_gate.hpp"
#include "obms/control/safety_state.hpp"
#include "tests/obms/harness.hpp"

namespace obms {
namespace {

using testing::Harness;

constexpr std::uint64_t kSafetyOperator = 7;

TEST(SafetyState, WireNamesReadBackToTheirState) {
  EXPECT_EQ(to_string(SafetyState::estop), "estop");
  EXPECT_EQ(to_string(SafetyState::fault), "fault");
  EXPECT_EQ(safety_of_state_name("estop"), SafetyState::estop);
  EXPECT_EQ(safety_of_state_name("fault"), SafetyState::fault);
  for (const char* mode : {"idle", "teleop", "autonomous", "replay", "", "Estop", "estop "}) {
    EXPECT_EQ(safety_of_state_name(mode), SafetyState::normal) << mode;
  }
}

TEST(SafetyState, TheRegistryRefusesModesNamedAfterASafetyState) {
  struct Named final : Mode {
    explicit Named(std::string_view n) : n_(n) {}
    [[nodiscard]] std::string_view name() const noexcept override { return n_; }
    common::Result<void> enter(Learner&) override { return {}; }
    void step(TickContext&, StepResult&) noexcept override {}
    [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::none; }
    [[nodiscard]] bool moves() const noexcept override { return false; }
    std::string_view n_;
  };
  auto r = ModeRegistry::with_builtins();
  EXPECT_FALSE(r.add(std::make_unique<Named>("estop")));
  EXPECT_FALSE(r.add(std::make_unique<Named>("fault")));
  EXPECT_TRUE(r.add(std::make_unique<Named>("mine")));
  EXPECT_EQ(r.state_names().back(), "fault");
  ASSERT_NE(r.idle(), nullptr);
  EXPECT_EQ(r.idle()->name(), "idle");
}

TEST(SafetyState, TheSnapshotCarriesTheStateAndTheActiveModesFlags) {
  Harness h;
  ASSERT_TRUE(h.started);
  const Snapshot& s = h.supervisor->snapshot();
  EXPECT_EQ(s.safety, SafetyState::normal);
  EXPECT_EQ(s.mode_flags, (ModeFlags{DrivePolicy::none, false, false}));

  h.board.set_lease(kSafetyOperator);
  h.tick();
  ASSERT_EQ(h.request(kSafetyOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
  h.tick();
  EXPECT_EQ(s.safety, SafetyState::normal);
  EXPECT_EQ(s.mode_flags, (ModeFlags{DrivePolicy::operator_drives, true, true}));
  // What the front ends read from the board, not only the supervisor's copy.
  Snapshot published;
  h.board.latest(published);
  EXPECT_EQ(published.mode_flags, s.mode_flags);

  // A bumper: estop, whatever the mode was; nothing runs, so no flag is on.
  h.robot.next_frame.bumper_bits = 0b1;
  h.tick();
  EXPECT_EQ(s.safety, SafetyState::estop);
  EXPECT_EQ(s.mode.view(), "estop");
  EXPECT_EQ(s.mode_flags, ModeFlags{});
  h.robot.next_frame.bumper_bits = 0;
  h.tick();
  EXPECT_EQ(s.safety, SafetyState::estop);  // latched until reset
  EXPECT_EQ(h.request(kSafetyOperator, "reset")["result"]["mode"], "idle");
  h.tick();
  EXPECT_EQ(s.safety, SafetyState::normal);

  // A HAL fault.
  h.robot.inject_status = hal::Status::error;
  h.tick();
  EXPECT_EQ(s.safety, SafetyState::fault);
  EXPECT_EQ(s.mode.view(), "fault");
  EXPECT_EQ(s.mode_flags, ModeFlags{});
}

TEST(SafetyState, TheMachinesFlagsAreTheActiveModesUnlessStopped) {
  auto registry = ModeRegistry::with_builtins();
  ModeMachine machine(registry);
  EXPECT_EQ(machine.flags(), (ModeFlags{DrivePolicy::none, false, false}));
  machine.switch_to(*registry.find("autonomous"), ModeReason::request);
  EXPECT_EQ(machine.flags(), (ModeFlags{DrivePolicy::operator_overrides, true, true}));
  machine.stop(SafetyState::estop, ModeReason::estop_request);
  EXPECT_EQ(machine.name(), "estop");
  EXPECT_EQ(machine.flags(), ModeFlags{});
  machine.clear();
  EXPECT_EQ(machine.name(), "idle");
  machine.stop(SafetyState::fault, ModeReason::hal_fault);
  EXPECT_EQ(machine.name(), "fault");
  EXPECT_EQ(machine.previous(), "idle");
}

TEST(SafetyState, SetModeRefusesTheSafetyStatesByName) {
  Harness h;
  h.board.set_lease(kSafetyOperator);
  h.tick();
  for (const char* state : {"estop", "fault"}) {
    const auto reply = h.request(kSafetyOperator, "set_mode", {{"mode", state}});
    EXPECT_EQ(reply["error"]["code"], "illegal_transition") << state;
  }
  EXPECT_EQ(h.request(kSafetyOperator, "estop")["result"]["mode"], "estop");
}

// --- The neutral latch (PROTOCOL.md section 6).

OperatorInput input_on(std::uint64_t epoch, std::uint64_t seq, std::optional<std::uint64_t> neutral_seq) {
  OperatorInput in;
  in.lease_epoch = epoch;
  in.holder = kSafetyOperator;
  in.has_command = true;
  in.seq = seq;
  in.neutral_seen = neutral_seq.has_value();
  in.neutral_seq = neutral_seq.value_or(0);
  return in;
}

TEST(NeutralLatch, AnOpenLatchAdmitsEveryCommand) {
  const NeutralLatch open{false, 3, 10};
  EXPECT_TRUE(neutral_latch_admits(open, input_on(3, 4, std::nullopt)));
  EXPECT_TRUE(neutral_latch_admits(open, input_on(9, 1, std::nullopt)));  // another lease: the latch is not set
}

TEST(NeutralLatch, ALatchAdmitsOnlyAfterANeutralCommandNewerThanTheStop) {
  // Stopped on lease 3 after seq 9: commands from seq 10 on are newer.
  const NeutralLatch latched{true, 3, 10};
  EXPECT_FALSE(neutral_latch_admits(latched, input_on(3, 12, std::nullopt)));  // no neutral at all
  EXPECT_FALSE(neutral_latch_admits(latched, input_on(3, 12, 9)));            // neutral, but before the stop
  EXPECT_TRUE(neutral_latch_admits(latched, input_on(3, 10, 10)));            // the neutral command itself
  EXPECT_TRUE(neutral_latch_admits(latched, input_on(3, 12, 11)));            // ... already replaced by a newer one
  // seq numbers are per lease: a neutral seq 11 of lease 4 says nothing about lease 3's stop.
  EXPECT_FALSE(neutral_latch_admits(latched, input_on(4, 12, 11)));
}

TEST(NeutralLatch, AFreshLeaseIsLatchedAndCountsFromItsFirstSeq) {
  const NeutralLatch fresh = NeutralLatch::fresh(5);
  EXPECT_EQ(fresh, (NeutralLatch{true, 5, 0}));
  EXPECT_FALSE(neutral_latch_admits(fresh, input_on(5, 1, std::nullopt)));
  EXPECT_TRUE(neutral_latch_admits(fresh, input_on(5, 2, 1)));
}

// The blackboard answers a drive with the rule the gate then applies: an
// accepted non-neutral drive is applied on the next tick, and a refused one
// would not have been (issue 15: no acknowledged command that never moves).
TEST(NeutralLatch, TheBlackboardAndTheGateDecideAlike) {
  struct Step {
    double l, r;
  };
  // Each script: the commands sent (seq 1, 2, ...) once the lease is held
  // and teleop entered (which latches), one tick after each.
  const std::vector<std::vector<Step>> scripts = {
      {{0.5, 0.5}},                           // not neutral first: refused
      {{0.0, 0.0}, {0.5, 0.5}},               // neutral, then motion: accepted
      {{0.0, 0.0}, {0.3, 0.3}, {0.0, 0.0}},   // neutral again is always accepted
      {{0.01, 0.0}, {0.4, -0.4}, {0.4, 0.4}}, // within the neutral band counts as neutral
  };
  for (std::size_t i = 0; i < scripts.size(); ++i) {
    Harness h;
    h.board.set_lease(kSafetyOperator);
    h.tick();
    ASSERT_EQ(h.request(kSafetyOperator, "set_mode", {{"mode", "teleop"}})["type"], "reply");
    h.tick();
    std::uint64_t seq = 0;
    for (const Step& c : scripts[i]) {
      const DriveVerdict v = h.post(kSafetyOperator, ++seq, c.l, c.r);
      h.tick();
      const bool applied = h.supervisor->snapshot().last_applied_seq == seq;
      EXPECT_EQ(v == DriveVerdict::accepted, applied) << "script " << i << " seq " << seq;
      EXPECT_EQ(h.supervisor->snapshot().neutral_required, !applied) << "script " << i << " seq " << seq;
    }
  }
}

}  // namespace
}  // namespace obms

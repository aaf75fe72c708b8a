// ModeMachine on its own (issue 26): the one place a mode change is recorded
// (DESIGN.md, PROTOCOL.md section 5). The machine does not judge set_mode
// requests (the supervisor refuses illegal ones: tests/obms/control/test_supervisor.cpp);
// what it owns is tested here: estop and fault override every mode, the
// active mode exits with the reason of the change, idle is what runs under a
// stop and after reset, and only a real change is counted and announced.

#include <gtest/gtest.h>

#include <memory>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "obms/control/mode_machine.hpp"
#include "obms/modes/builtin.hpp"

namespace obms {
namespace {

// A mode that remembers why it exited; its declarations are the test's.
class ProbeMode final : public Mode {
 public:
  ProbeMode(std::string name, DrivePolicy policy, bool moves, std::vector<ModeReason>& exits)
      : name_(std::move(name)), policy_(policy), moves_(moves), exits_(exits) {}
  [[nodiscard]] std::string_view name() const noexcept override { return name_; }
  common::Result<void> enter(Learner&) override { return {}; }
  void step(TickContext&, StepResult& out) noexcept override { out.target = {}; }
  void exit(ModeReason why) noexcept override { exits_.push_back(why); }
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return policy_; }
  [[nodiscard]] bool moves() const noexcept override { return moves_; }

 private:
  std::string name_;
  DrivePolicy policy_;
  bool moves_;
  std::vector<ModeReason>& exits_;
};

// idle, a teleop-like "drive", an autonomous-like "auto" and a "still" mode
// that takes no commands and does not move; each records its exits.
struct Machine {
  std::vector<ModeReason> idle_exits, drive_exits, auto_exits, still_exits;
  std::vector<std::string> announced;
  ModeRegistry registry;
  std::unique_ptr<ModeMachine> machine;

  Machine() {
    registry.add(std::make_unique<ProbeMode>("idle", DrivePolicy::none, false, idle_exits));
    registry.add(std::make_unique<ProbeMode>("drive", DrivePolicy::operator_drives, true, drive_exits));
    registry.add(std::make_unique<ProbeMode>("auto", DrivePolicy::operator_overrides, true, auto_exits));
    registry.add(std::make_unique<ProbeMode>("still", DrivePolicy::none, false, still_exits));
    machine = std::make_unique<ModeMachine>(registry);
    machine->on_change([this](std::string_view name) { announced.emplace_back(name); });
  }
  Mode& mode(std::string_view name) { return *registry.find(name); }
};

TEST(ModeMachine, RefusesARegistryWithoutIdle) {
  ModeRegistry modes;
  modes.add(std::make_unique<TeleopMode>());
  EXPECT_THROW({ const ModeMachine machine(modes); }, std::invalid_argument);
}

TEST(ModeMachine, StartsIdleAndNormalWithNoChangeRecorded) {
  Machine m;
  EXPECT_EQ(m.machine->name(), "idle");
  EXPECT_EQ(&m.machine->active(), &m.mode("idle"));
  EXPECT_EQ(m.machine->safety(), SafetyState::normal);
  EXPECT_TRUE(m.machine->idle());
  EXPECT_FALSE(m.machine->moving());
  EXPECT_EQ(m.machine->reason(), ModeReason::start);
  EXPECT_EQ(m.machine->changes(), 0u);
  EXPECT_TRUE(m.announced.empty());
}

TEST(ModeMachine, ASwitchExitsTheOldModeWithItsReasonAndRecordsTheChange) {
  Machine m;
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  EXPECT_EQ(m.machine->name(), "drive");
  EXPECT_EQ(m.machine->previous(), "idle");
  EXPECT_EQ(m.machine->reason(), ModeReason::request);
  EXPECT_EQ(m.machine->changes(), 1u);
  EXPECT_EQ(m.idle_exits, std::vector<ModeReason>{ModeReason::request});
  EXPECT_EQ(m.announced, std::vector<std::string>{"drive"});

  m.machine->to_idle(ModeReason::operator_lost);
  EXPECT_EQ(m.machine->name(), "idle");
  EXPECT_EQ(m.machine->previous(), "drive");
  EXPECT_EQ(m.machine->reason(), ModeReason::operator_lost);
  EXPECT_EQ(m.machine->changes(), 2u);
  EXPECT_EQ(m.drive_exits, std::vector<ModeReason>{ModeReason::operator_lost});
  EXPECT_EQ((m.announced), (std::vector<std::string>{"drive", "idle"}));
}

TEST(ModeMachine, SwitchingToTheActiveModeIsNoChange) {
  Machine m;
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  // teleop -> teleop is legal (PROTOCOL.md section 5) and changes nothing:
  // the mode does not exit, and no mode event goes out.
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  EXPECT_TRUE(m.drive_exits.empty());
  EXPECT_EQ(m.machine->changes(), 1u);
  EXPECT_EQ(m.machine->previous(), "idle");
  EXPECT_EQ(m.announced.size(), 1u);
}

TEST(ModeMachine, EstopOverridesTheModeAndLeavesIdleToRunUnderIt) {
  Machine m;
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  m.machine->stop(SafetyState::estop, ModeReason::bumper);
  EXPECT_EQ(m.machine->name(), "estop");
  EXPECT_EQ(m.machine->safety(), SafetyState::estop);
  EXPECT_EQ(&m.machine->active(), &m.mode("idle"));  // wheels at zero, and what runs after reset
  EXPECT_EQ(m.drive_exits, std::vector<ModeReason>{ModeReason::bumper});
  EXPECT_EQ(m.machine->previous(), "drive");
  EXPECT_EQ(m.machine->reason(), ModeReason::bumper);
  EXPECT_EQ(m.announced.back(), "estop");
  EXPECT_FALSE(m.machine->idle());
  EXPECT_FALSE(m.machine->moving());
  EXPECT_FALSE(m.machine->mode_drives());

  // Whatever mode is made active meanwhile, the state is estop and nothing moves.
  m.machine->switch_to(m.mode("auto"), ModeReason::request);
  EXPECT_EQ(m.machine->name(), "estop");
  EXPECT_FALSE(m.machine->moving());
  EXPECT_FALSE(m.machine->mode_drives());
}

TEST(ModeMachine, FaultIsItsOwnStateWithTheHalReason) {
  Machine m;
  m.machine->switch_to(m.mode("auto"), ModeReason::request);
  m.machine->stop(SafetyState::fault, ModeReason::hal_fault);
  EXPECT_EQ(m.machine->name(), "fault");
  EXPECT_EQ(m.machine->safety(), SafetyState::fault);
  EXPECT_EQ(m.auto_exits, std::vector<ModeReason>{ModeReason::hal_fault});
  EXPECT_EQ(m.machine->previous(), "auto");
  EXPECT_EQ(m.machine->reason(), ModeReason::hal_fault);
  EXPECT_FALSE(m.machine->moving());
}

TEST(ModeMachine, ResetLeavesTheSafetyStateForIdle) {
  Machine m;
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  m.machine->stop(SafetyState::estop, ModeReason::estop_request);
  const auto changes = m.machine->changes();
  m.machine->clear();
  EXPECT_EQ(m.machine->safety(), SafetyState::normal);
  EXPECT_EQ(m.machine->name(), "idle");
  EXPECT_TRUE(m.machine->idle());
  EXPECT_EQ(m.machine->previous(), "estop");
  EXPECT_EQ(m.machine->reason(), ModeReason::reset);
  EXPECT_EQ(m.machine->changes(), changes + 1);
  EXPECT_EQ(m.announced.back(), "idle");
}

TEST(ModeMachine, ResetLandsInIdleWhateverModeWasActiveUnderTheStop) {
  Machine m;
  m.machine->stop(SafetyState::fault, ModeReason::hal_fault);
  m.machine->switch_to(m.mode("auto"), ModeReason::request);  // hidden under the fault
  m.machine->clear();
  EXPECT_EQ(m.machine->name(), "idle");
  EXPECT_EQ(&m.machine->active(), &m.mode("idle"));
  EXPECT_FALSE(m.machine->moving());
}

TEST(ModeMachine, AStopWhileAlreadyStoppedIsNoNewChange) {
  Machine m;
  m.machine->stop(SafetyState::estop, ModeReason::estop_request);
  ASSERT_EQ(m.machine->changes(), 1u);
  m.machine->stop(SafetyState::estop, ModeReason::bumper);
  EXPECT_EQ(m.machine->changes(), 1u);
  EXPECT_EQ(m.machine->reason(), ModeReason::estop_request);  // the change that happened
  EXPECT_EQ(m.announced.size(), 1u);
}

TEST(ModeMachine, MovingAndModeDrivesFollowTheModesDeclarations) {
  Machine m;
  m.machine->switch_to(m.mode("drive"), ModeReason::request);
  EXPECT_TRUE(m.machine->moving());
  EXPECT_FALSE(m.machine->mode_drives());  // the operator drives: the network may be replaced
  EXPECT_FALSE(m.machine->idle());

  m.machine->switch_to(m.mode("auto"), ModeReason::request);
  EXPECT_TRUE(m.machine->moving());
  EXPECT_TRUE(m.machine->mode_drives());  // the network drives: model_load must wait

  // A mode that holds still is neither idle nor moving.
  m.machine->switch_to(m.mode("still"), ModeReason::request);
  EXPECT_FALSE(m.machine->moving());
  EXPECT_FALSE(m.machine->mode_drives());
  EXPECT_FALSE(m.machine->idle());
}

}  // namespace
}  // namespace obms

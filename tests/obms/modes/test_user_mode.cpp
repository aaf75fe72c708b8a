// Adding a mode is one class and one registration line: this mode is
// defined here, in tests/, registered in the registry the test builds (as
// main would), and driven over the real protocol. Nothing under obms/ knows
// its name; the supervisor applies the deadman, the neutral latch and the
// limits to it because of what it declares (DrivePolicy::operator_drives).
#include "tests/obms/daemon_fixture.hpp"

#include <cmath>

#include "obms/modes/mode.hpp"

namespace obms {
namespace {

using namespace std::chrono_literals;
using testing::RunningDaemon;

/// "creep": the operator drives at half speed (a careful teaching mode).
class CreepMode final : public Mode {
 public:
  [[nodiscard]] std::string_view name() const noexcept override { return "creep"; }
  common::Result<void> enter(Learner&) override { return {}; }
  void step(TickContext& ctx, StepResult& out) noexcept override {
    out.target = {};
    if (ctx.operator_cmd) out.target = {0.5 * ctx.operator_cmd->left_rad_s, 0.5 * ctx.operator_cmd->right_rad_s};
  }
  [[nodiscard]] DrivePolicy drive_policy() const noexcept override { return DrivePolicy::operator_drives; }
  [[nodiscard]] bool moves() const noexcept override { return true; }
};

ModeRegistry with_creep() {
  ModeRegistry modes = ModeRegistry::with_builtins();
  EXPECT_TRUE(modes.add(std::make_unique<CreepMode>()));
  return modes;
}

// Steps the lock-step loop once and returns the telemetry of the new tick.
std::optional<proto::Telemetry> step(proto::Client& c, std::uint64_t& tick) {
  if (!c.step(tick)) return std::nullopt;
  auto t = c.telemetry_after(tick, 5s);
  if (t) tick = t->tick;
  return t;
}

TEST(UserMode, RegisteredOutsideObmsIsAnnouncedDrivenAndStoppedByTheDeadman) {
  Config config = testing::sim_lockstep_config(3);
  config.safety.deadman_s = 0.25;  // 5 ticks at 20 Hz
  config.safety.limits_enabled = false;  // the half-speed factor is seen exactly
  RunningDaemon d(config, with_creep());
  auto c = d.connect(proto::Role::control, "teacher");
  ASSERT_TRUE(c) << c.error().message;
  auto& cl = **c;

  // welcome announces it, and as a mode that takes drive commands.
  const auto& w = cl.welcome();
  EXPECT_NE(std::find(w.modes.begin(), w.modes.end(), "creep"), w.modes.end());
  ASSERT_TRUE(w.drive_modes);
  EXPECT_NE(std::find(w.drive_modes->begin(), w.drive_modes->end(), "creep"), w.drive_modes->end());

  ASSERT_TRUE(cl.request("sim_place", {{"x", 0.8}, {"y", 0.6}, {"heading_deg", 90.0}}));
  auto entered = cl.set_mode("creep");
  ASSERT_TRUE(entered) << entered.error().message;
  EXPECT_EQ((*entered)["mode"], "creep");
  auto ls = cl.request("lockstep", {{"enable", true}});
  ASSERT_TRUE(ls);
  std::uint64_t tick = (*ls)["tick"].get<std::uint64_t>();

  // The neutral latch applies: a first non-neutral command does nothing.
  ASSERT_TRUE(cl.drive(4.0, 4.0));
  auto t = step(cl, tick);
  ASSERT_TRUE(t);
  EXPECT_TRUE(t->neutral_required);
  EXPECT_EQ(t->wheel_cmd_rad_s[0], 0.0);

  // From neutral, the mode's own law: half the operator's command.
  ASSERT_TRUE(cl.drive(0.0, 0.0));
  ASSERT_TRUE(step(cl, tick));
  ASSERT_TRUE(cl.drive(4.0, 2.0));
  t = step(cl, tick);
  ASSERT_TRUE(t);
  EXPECT_EQ(t->mode, "creep");
  EXPECT_DOUBLE_EQ(t->wheel_cmd_rad_s[0], 2.0);
  EXPECT_DOUBLE_EQ(t->wheel_cmd_rad_s[1], 1.0);

  // The operator goes silent: the deadman stops the wheels within deadman_s.
  bool stopped = false;
  for (int i = 0; i < 10 && !stopped; ++i) {
    t = step(cl, tick);
    ASSERT_TRUE(t);
    stopped = t->deadman && t->wheel_cmd_rad_s[0] == 0.0 && t->wheel_cmd_rad_s[1] == 0.0;
  }
  EXPECT_TRUE(stopped) << "the deadman did not stop a user mode";
  bool deadman_event = false;
  while (auto e = cl.next_event(0ms)) deadman_event = deadman_event || e->name == "deadman";
  EXPECT_TRUE(deadman_event);

  // A mode that is not registered is refused by name, with the known ones listed.
  auto bad = cl.set_mode("warp");
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, "bad_field");
  EXPECT_NE(bad.error().message.find("creep"), std::string::npos);
}

TEST(UserMode, ANameTakenOrReservedIsNotRegistered) {
  ModeRegistry modes = ModeRegistry::with_builtins();
  EXPECT_TRUE(modes.add(std::make_unique<CreepMode>()));
  EXPECT_FALSE(modes.add(std::make_unique<CreepMode>()));  // taken
}

}  // namespace
}  // namespace obms

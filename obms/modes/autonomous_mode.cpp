#include "obms/modes/builtin.hpp"

namespace obms {

common::Result<void> AutonomousMode::enter(Learner& learner) {
  if (learner.units() == 0) {
    return common::fail("no_model", "autonomous mode needs a trained network: it has 0 units (teach it in teleop "
                                    "with learning on, or model_load one)");
  }
  return {};
}

void AutonomousMode::step(TickContext& ctx, StepResult& out) noexcept {
  std::array<double, 2> net{};
  const bool ok = ctx.learner.predict(ctx.frame, net);
  if (ok) out.learner_out = net;
  if (ctx.operator_cmd) {
    // Intervention: the operator's correction wins and is what gets learned.
    out.intervention = true;
    out.target = *ctx.operator_cmd;
    if (ctx.learning) {
      learn::StepInfo info;
      out.learned = ctx.learner.learn(ctx.frame, ctx.taught_cmd.value_or(*ctx.operator_cmd), info);
      out.unit_added = out.learned && info.allocated;
    }
    return;
  }
  // Bad readings: stop rather than guess.
  out.target = ok ? hal::WheelCommand{net[0], net[1]} : hal::WheelCommand{};
}

}  // namespace obms

// TeleopMode: the template to copy for a new mode (see README.md here).
#include "obms/modes/builtin.hpp"

namespace obms {

void TeleopMode::step(TickContext& ctx, StepResult& out) noexcept {
  // No fresh command: stand still (the supervisor has already zeroed the
  // wheels for the deadman; this keeps the mode's own answer consistent).
  if (!ctx.operator_cmd) {
    out.target = {};
    return;
  }
  out.target = *ctx.operator_cmd;
  if (ctx.learning) {
    learn::StepInfo info;
    out.learned = ctx.learner.learn(ctx.frame, *ctx.operator_cmd, info);
    out.unit_added = out.learned && info.allocated;
  }
}

}  // namespace obms

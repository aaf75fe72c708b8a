// TeleopMode: the template to copy for a new mode (see README.md here).
#include "obms/modes/builtin.hpp"
#include "obms/modes/perturbation.hpp"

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
    // The network learns the operator's own command, as the limits let the
    // wheels have it (ctx.taught_cmd) ...
    learn::StepInfo info;
    out.learned = ctx.learner.learn(ctx.frame, ctx.taught_cmd.value_or(*ctx.operator_cmd), info);
    out.unit_added = out.learned && info.allocated;
    // ... while the robot executes it plus the teaching perturbation, if one
    // is configured (DART; never on a neutral command). Limits come after.
    if (ctx.teaching != nullptr) {
      if (const auto d = ctx.teaching->step(*ctx.operator_cmd, ctx.period_s)) {
        out.target.left_rad_s += d->left_rad_s;
        out.target.right_rad_s += d->right_rad_s;
        out.perturbation = d;
      }
    }
  }
}

}  // namespace obms

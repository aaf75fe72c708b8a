#include "obms/modes/registry.hpp"

#include "obms/modes/builtin.hpp"

namespace obms {

ModeRegistry ModeRegistry::with_builtins() {
  ModeRegistry r;
  r.add(std::make_unique<IdleMode>());
  r.add(std::make_unique<TeleopMode>());
  r.add(std::make_unique<AutonomousMode>());
  return r;
}

bool ModeRegistry::add(std::unique_ptr<Mode> mode) {
  if (!mode || find(mode->name()) != nullptr || safety_of_state_name(mode->name()) != SafetyState::normal ||
      mode->name().empty() || mode->name().size() > 23) {
    return false;
  }
  modes_.push_back(std::move(mode));
  return true;
}

Mode* ModeRegistry::idle() const noexcept { return find("idle"); }

Mode* ModeRegistry::find(std::string_view name) const noexcept {
  for (const auto& m : modes_) {
    if (m->name() == name) return m.get();
  }
  return nullptr;
}

std::vector<std::string> ModeRegistry::names() const {
  std::vector<std::string> out;
  for (const auto& m : modes_) out.emplace_back(m->name());
  return out;
}

std::vector<std::string> ModeRegistry::state_names() const {
  std::vector<std::string> out = names();
  out.emplace_back(to_string(SafetyState::estop));
  out.emplace_back(to_string(SafetyState::fault));
  return out;
}

std::vector<std::string> ModeRegistry::drive_names() const {
  std::vector<std::string> out;
  for (const auto& m : modes_) {
    if (m->drive_policy() != DrivePolicy::none) out.emplace_back(m->name());
  }
  return out;
}

}  // namespace obms

#pragma once
// The modes a daemon knows, by name. Built in main (no global registry):
// ModeRegistry::with_builtins() and then add() for user modes.

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "obms/modes/mode.hpp"

namespace obms {

class ModeRegistry {
 public:
  /// idle, teleop and autonomous.
  static ModeRegistry with_builtins();
  /// Adds a mode; false when the name is taken or reserved (estop, fault).
  bool add(std::unique_ptr<Mode> mode);
  /// The idle mode (the built-in "idle": the start mode and the fallback
  /// after any stop), or nullptr when it was not registered.
  [[nodiscard]] Mode* idle() const noexcept;
  /// The mode called `name`, or nullptr.
  [[nodiscard]] Mode* find(std::string_view name) const noexcept;
  /// Every name, in registration order.
  [[nodiscard]] std::vector<std::string> names() const;
  /// Every state the daemon can be in, as welcome.modes lists them: the
  /// registered modes, then estop and fault.
  [[nodiscard]] std::vector<std::string> state_names() const;
  /// The modes that take drive commands (welcome.drive_modes).
  [[nodiscard]] std::vector<std::string> drive_names() const;

 private:
  std::vector<std::unique_ptr<Mode>> modes_;
};

}  // namespace obms

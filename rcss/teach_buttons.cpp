#include "rcss/teach_buttons.hpp"

#include <algorithm>
#include <array>

namespace rcss {

namespace {

constexpr std::array kNamed{
    std::pair{"success", TeachAction::success},         std::pair{"failure", TeachAction::failure},
    std::pair{"discard", TeachAction::discard},         std::pair{"demonstration", TeachAction::demonstration},
    std::pair{"trial", TeachAction::trial},             std::pair{"reset", TeachAction::reset_episode},
    std::pair{"place", TeachAction::place},             std::pair{"consolidate", TeachAction::consolidate},
    std::pair{"save", TeachAction::save},               std::pair{"estop", TeachAction::estop},
    std::pair{"clear", TeachAction::clear_stop},        std::pair{"help", TeachAction::help},
};

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  return s;
}

}  // namespace

TeachButtons default_js_teach_buttons() {
  return {{0, TeachAction::success},       {1, TeachAction::failure}, {2, TeachAction::discard},
          {3, TeachAction::demonstration}, {5, TeachAction::trial},   {6, TeachAction::reset_episode},
          {7, TeachAction::place}};
}

TeachButtons default_evdev_teach_buttons() {
  return {{304, TeachAction::success},       {305, TeachAction::failure}, {307, TeachAction::discard},
          {308, TeachAction::demonstration}, {311, TeachAction::trial},   {314, TeachAction::reset_episode},
          {315, TeachAction::place}};
}

const char* teach_action_name(TeachAction a) noexcept {
  for (const auto& [name, action] : kNamed) {
    if (action == a) return name;
  }
  return "none";
}

common::Result<TeachButtons> apply_teach_buttons(std::string_view spec, TeachButtons base, std::size_t max_button,
                                                 std::size_t deadman_button) {
  // A deadman moved onto a default's button wins: that action has no
  // button unless the mapping gives it one (a drive config stays valid).
  std::erase_if(base, [&](const auto& b) { return b.first == deadman_button; });
  std::vector<TeachAction> given;
  for (std::size_t pos = 0; pos < spec.size();) {
    const std::size_t comma = std::min(spec.find(',', pos), spec.size());
    const std::string_view entry = trim(spec.substr(pos, comma - pos));
    pos = comma + 1;
    if (entry.empty()) continue;  // "a=1," or "": nothing to assign
    const std::string shown(entry);
    const auto bad = [&](const std::string& why) {
      return common::fail("config", "teach button \"" + shown + "\": " + why +
                                        " (expected ACTION=BUTTON, e.g. success=0 or trial=none)");
    };
    const std::size_t eq = entry.find('=');
    if (eq == std::string_view::npos) return bad("no '='");
    const std::string_view name = trim(entry.substr(0, eq));
    const std::string_view value = trim(entry.substr(eq + 1));
    const auto named = std::find_if(kNamed.begin(), kNamed.end(), [&](const auto& n) { return name == n.first; });
    if (named == kNamed.end()) {
      return bad("unknown action (one of success, failure, discard, demonstration, trial, reset, place, consolidate, "
                 "save, estop, clear, help)");
    }
    const TeachAction action = named->second;
    if (std::find(given.begin(), given.end(), action) != given.end()) return bad("the action is given twice");
    given.push_back(action);
    std::erase_if(base, [&](const auto& b) { return b.second == action; });
    if (value == "none") continue;
    if (value.empty() || value.size() > 6 || value.find_first_not_of("0123456789") != std::string_view::npos) {
      return bad("the button must be a number 0.." + std::to_string(max_button) + " or none");
    }
    const std::size_t button = std::stoul(std::string(value));
    if (button > max_button) return bad("the button must be a number 0.." + std::to_string(max_button) + " or none");
    if (button == deadman_button) return bad("button " + std::to_string(button) + " is the deadman");
    base.emplace_back(button, action);
  }
  // Checked over the result: a new assignment onto a default's button is a
  // conflict too (move that default elsewhere, or to none).
  for (std::size_t i = 0; i < base.size(); ++i) {
    for (std::size_t k = i + 1; k < base.size(); ++k) {
      if (base[i].first == base[k].first) {
        return common::fail("config", "teach buttons: button " + std::to_string(base[i].first) + " has two actions, " +
                                          teach_action_name(base[i].second) + " and " +
                                          teach_action_name(base[k].second) + " (give one of them another button or none)");
      }
    }
  }
  return base;
}

std::string teach_buttons_text(const TeachButtons& buttons) {
  std::string out;
  for (const auto& [button, action] : buttons) {
    out += (out.empty() ? "" : ", ") + std::string(teach_action_name(action)) + "=" + std::to_string(button);
  }
  return out;
}

}  // namespace rcss

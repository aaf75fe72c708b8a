#pragma once
// rcss teach's keys and joystick buttons (issue 29): what a press means to
// the teach session, the default buttons of both joystick APIs, and their
// reassignment by the config file ([joystick] teach_buttons,
// [joystick.evdev] teach_buttons) and `rcss teach --buttons`. In the input
// library, so that the config reader checks a mapping when it is read.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "common/result.hpp"

namespace rcss {

/// What a key press means to the teach session, besides driving.
enum class TeachAction : std::uint8_t {
  none,           ///< not a teach key (a drive key, or unknown)
  demonstration,  ///< '1': episode_start demonstration
  trial,          ///< '2': episode_start trial
  reset_episode,  ///< '3': episode_start reset
  success,        ///< 'y': episode_end success
  failure,        ///< 'n': episode_end failure
  discard,        ///< 'x': episode_end aborted, discarded (demonstration, correction)
  consolidate,    ///< 'c': model_consolidate
  save,           ///< 'm': model_save
  place,          ///< 'p': sim_place at the next start (then reset when in estop)
  estop,          ///< 'e': estop
  clear_stop,     ///< 'r': reset (clears an estop)
  help,           ///< 'h', '?': the key list again
};

/// Buttons and their actions (button number of the js API, or evdev code).
using TeachButtons = std::vector<std::pair<std::size_t, TeachAction>>;

/// The default buttons of the joystick API (xpad numbering: 0 A success,
/// 1 B failure, 2 X discard, 3 Y demonstration, 5 right shoulder trial,
/// 6 back reset, 7 start place; 4, the left shoulder, is the deadman).
[[nodiscard]] TeachButtons default_js_teach_buttons();
/// The same for evdev codes (BTN_SOUTH 304, BTN_EAST 305, BTN_NORTH 307,
/// BTN_WEST 308, BTN_TR 311, BTN_SELECT 314, BTN_START 315; BTN_TL 310 is
/// the deadman).
[[nodiscard]] TeachButtons default_evdev_teach_buttons();

/// The action's name in a mapping: success, failure, discard,
/// demonstration, trial, reset, place, consolidate, save, estop, clear, help.
[[nodiscard]] const char* teach_action_name(TeachAction a) noexcept;

/// `base` with the assignments of `spec`: "ACTION=BUTTON[,ACTION=BUTTON...]"
/// (spaces allowed around each part), ACTION a teach_action_name(), BUTTON
/// a number 0..max_button or `none` (the action gets no button). An action
/// given leaves its old button; a default on the deadman's button is
/// dropped (the deadman wins). Errors ("config", naming the entry): an
/// unknown action, a bad number, one action given twice, two actions on
/// one button, an action on the deadman's button. "" = base.
[[nodiscard]] common::Result<TeachButtons> apply_teach_buttons(std::string_view spec, TeachButtons base,
                                                               std::size_t max_button, std::size_t deadman_button);

/// "success=0, failure=1, ..." (the mapping as it is given), for help texts.
[[nodiscard]] std::string teach_buttons_text(const TeachButtons& buttons);

}  // namespace rcss

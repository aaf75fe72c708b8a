#pragma once
// The interactive command sources of the drive loop: a joystick (any fd
// delivering js_event records) and the keyboard of the terminal.

#include <cstdio>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "rcss/config.hpp"
#include "rcss/drive.hpp"
#include "rcss/evdev.hpp"
#include "rcss/joystick.hpp"
#include "rcss/joystick_teleop.hpp"
#include "rcss/keyboard.hpp"
#include "rcss/terminal.hpp"

namespace rcss {

/// Joystick -> binding -> deadman gate -> TeleopMapping.
class JoystickSource final : public CommandSource {
 public:
  JoystickSource(JoystickReader reader, const JoystickBinding& binding, const TeleopConfig& config) noexcept
      : reader_(std::move(reader)), teleop_(binding, config) {}
  [[nodiscard]] int fd() const noexcept override { return reader_.fd(); }
  SourceStatus service(common::Duration now) override;
  [[nodiscard]] WheelCommand desired(common::Duration now) override;
  /// Motion needs a release, neutral stick and a fresh deadman press.
  void require_fresh_input() override { teleop_.require_fresh_press(); }
  [[nodiscard]] std::string loss_reason() const override;
  /// The reader (tests inspect what it saw).
  [[nodiscard]] const JoystickReader& reader() const noexcept { return reader_; }
  /// The buttons pressed (live, not held at open) since the last call, in
  /// order, each record on its own: a press and release within one read
  /// still counts (rcss teach's button actions). At most 64 are kept.
  [[nodiscard]] std::vector<std::size_t> take_presses();

 private:
  void note_presses(const std::array<bool, kMaxJoystickButtons>& button,
                    const std::array<bool, kMaxJoystickButtons>& from_init) noexcept;
  std::vector<bool> live_ = std::vector<bool>(kMaxJoystickButtons, false);
  std::array<std::size_t, 64> presses_{};
  std::size_t press_count_ = 0;
  JoystickReader reader_;
  JoystickTeleop teleop_;
};

/// evdev device -> binding -> deadman gate -> TeleopMapping.
class EvdevSource final : public CommandSource {
 public:
  EvdevSource(EvdevReader reader, const EvdevBinding& binding, const TeleopConfig& config) noexcept
      : reader_(std::move(reader)), teleop_(binding, config) {}
  [[nodiscard]] int fd() const noexcept override { return reader_.fd(); }
  SourceStatus service(common::Duration now) override;
  [[nodiscard]] WheelCommand desired(common::Duration /*now*/) override { return teleop_.update(reader_.state()); }
  /// Motion needs a release, neutral stick and a fresh deadman press.
  void require_fresh_input() override { teleop_.require_fresh_press(); }
  [[nodiscard]] std::string loss_reason() const override;
  /// The reader (tests inspect what it saw).
  [[nodiscard]] const EvdevReader& reader() const noexcept { return reader_; }
  /// The buttons pressed (live, not held at open) since the last call, in
  /// order, each record on its own: a press and release within one read
  /// still counts (rcss teach's button actions). At most 64 are kept.
  [[nodiscard]] std::vector<std::size_t> take_presses();

 private:
  void note_presses(const std::array<bool, KEY_CNT>& button,
                    const std::array<bool, KEY_CNT>& from_init) noexcept;
  std::vector<bool> live_ = std::vector<bool>(KEY_CNT, false);
  std::array<std::size_t, 64> presses_{};
  std::size_t press_count_ = 0;
  EvdevReader reader_;
  EvdevTeleop teleop_;
};

/// Picks the API for `path`: a file named eventN is evdev, jsN the joystick
/// API; any other name is evdev when it is a character device answering
/// EVIOCGVERSION, else the joystick API (a FIFO named otherwise keeps the
/// historical js behaviour). `forced` (config joystick.api) wins when set.
[[nodiscard]] JoystickApi choose_joystick_api(const std::string& path, std::optional<JoystickApi> forced);

/// Keys of the terminal on `tty_fd` (in raw mode for the source's lifetime);
/// a status line goes to `out`.
class KeyboardSource final : public CommandSource {
 public:
  /// Reads keys from a terminal already in raw mode (enter it before
  /// connecting, so no key typed meanwhile is lost or stale).
  [[nodiscard]] static std::unique_ptr<KeyboardSource> open(std::unique_ptr<RawTerminal> term, std::FILE* out,
                                                            const TeleopConfig& config, const KeyboardSettings& keys);
  ~KeyboardSource() override;
  KeyboardSource(const KeyboardSource&) = delete;
  KeyboardSource& operator=(const KeyboardSource&) = delete;

  [[nodiscard]] int fd() const noexcept override { return term_->fd(); }
  SourceStatus service(common::Duration now) override;
  [[nodiscard]] WheelCommand desired(common::Duration /*now*/) override { return keys_.command(); }
  /// Back to zero: a new key press is needed.
  void require_fresh_input() override { keys_.stop(); }
  [[nodiscard]] std::string loss_reason() const override { return "terminal closed"; }
  void show(const WheelCommand& sent) override;
  void before_suspend() override;
  void after_resume() override;

 private:
  KeyboardSource(std::unique_ptr<RawTerminal> term, std::FILE* out, const TeleopConfig& config,
                 const KeyboardSettings& keys) noexcept;
  std::unique_ptr<RawTerminal> term_;
  std::FILE* out_;
  KeyDecoder decoder_;
  KeyboardTeleop keys_;
  common::Duration last_byte_{0};
  bool quit_ = false;
};

}  // namespace rcss

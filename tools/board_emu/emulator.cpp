#include "tools/board_emu/emulator.hpp"

#include <unistd.h>

#include <cerrno>
#include <cmath>

namespace board_emu {

using hal::serial::BoardKind;
using namespace std::chrono_literals;

void KinematicPlant::step(common::Duration dt, const std::array<double, 2>& setpoint) {
  const double s = common::to_seconds(dt);
  const double alpha = 1.0 - std::exp(-s / 0.05);
  for (std::size_t i = 0; i < 2; ++i) {
    speed_[i] += (setpoint[i] - speed_[i]) * alpha;
    angle_rad_[i] += speed_[i] * s;
  }
  heading_deg_ += (speed_[1] - speed_[0]) * 0.08 / 0.40 * s * 57.29577951308232;
  heading_deg_ = std::remainder(heading_deg_, 360.0);
}

std::array<std::int64_t, 2> KinematicPlant::encoder_ticks() const {
  return {std::llround(angle_rad_[0] * ticks_per_rad_), std::llround(angle_rad_[1] * ticks_per_rad_)};
}

ScmInputs KinematicPlant::sensors() const {
  ScmInputs in;
  in.sonar_count = sonar_count_;
  for (std::size_t i = 0; i < sonar_count_ && i < in.sonar_range_m.size(); ++i) in.sonar_range_m[i] = sonar_range_m;
  in.compass_heading_deg = heading_deg_;
  in.bumper_bits = bumper_bits;
  return in;
}

BoardEmulator::BoardEmulator(Plant& plant, FaultOptions faults, std::uint8_t mcm_protocol_version,
                             std::uint8_t scm_protocol_version)
    : plant_(plant),
      faults_(faults),
      mcm_(mcm_protocol_version),
      bus_("scm expansion bus"),
      compass_chip_(std::make_shared<hal::i2c::SimCmps>()),
      ranger_chip_(std::make_shared<hal::i2c::SimSrf08>()),
      power_chip_(std::make_shared<hal::i2c::SimIna226>(0.002)),
      scm_(&bus_, scm_protocol_version),
      rng_(faults.seed) {
  bus_.attach(0x60, compass_chip_);
  bus_.attach(0x70, ranger_chip_);
  bus_.attach(0x40, power_chip_);  // the INA226 default address (A0 = A1 = GND)
}

void BoardEmulator::attach(BoardKind board, hal::serial::Fd fd) {
  Line& l = line(board);
  l.fd = std::move(fd);
  l.decoder.reset();
  l.inbox.clear();
  l.outbox.clear();
}

void BoardEmulator::detach(BoardKind board) {
  Line& l = line(board);
  l.fd.reset();
  l.inbox.clear();
  l.outbox.clear();
}

std::array<int, 2> BoardEmulator::fds() const noexcept { return {mcm_line_.fd.get(), scm_line_.fd.get()}; }

std::uint32_t BoardEmulator::rx_bad_frames(BoardKind board) const noexcept {
  const auto& s = (board == BoardKind::mcm ? mcm_line_ : scm_line_).decoder.stats();
  return s.bad_crc + s.bad_length;
}

std::vector<Event> BoardEmulator::take_events() {
  std::vector<Event> out;
  out.swap(events_);
  return out;
}

void BoardEmulator::event(common::Duration now, std::string what) {
  events_.push_back(Event{common::to_seconds(now), std::move(what)});
}

void BoardEmulator::corrupt(std::vector<std::uint8_t>& bytes) {
  if (faults_.bit_error_rate <= 0.0) return;
  std::bernoulli_distribution flip(std::fmin(1.0, faults_.bit_error_rate));
  for (auto& b : bytes) {
    for (unsigned bit = 0; bit < 8; ++bit) {
      if (flip(rng_)) b = static_cast<std::uint8_t>(b ^ (1U << bit));
    }
  }
}

bool BoardEmulator::silent(common::Duration now) const noexcept {
  if (faults_.silence_after_s < 0.0) return false;
  const double t = common::to_seconds(now);
  return t >= faults_.silence_after_s && t < faults_.silence_after_s + faults_.silence_for_s;
}

void BoardEmulator::send(Line& l, const Frame& f, common::Duration now) {
  if (!l.fd.valid()) return;
  std::array<std::uint8_t, hal::serial::kMaxFrameSize> buf{};
  const std::size_t n = hal::serial::encode(f, buf);
  std::vector<std::uint8_t> bytes(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  corrupt(bytes);
  l.outbox.emplace_back(now + std::chrono::milliseconds(faults_.delay_ms), std::move(bytes));
}

void BoardEmulator::service(Line& l, BoardKind b, common::Duration now) {
  if (!l.fd.valid()) return;
  const bool dead = silent(now);
  std::array<std::uint8_t, 512> buf{};
  for (;;) {
    const ssize_t n = ::read(l.fd.get(), buf.data(), buf.size());
    if (n <= 0) break;
    if (dead) continue;  // the line is cut: input is lost
    std::vector<std::uint8_t> bytes(buf.begin(), buf.begin() + n);
    corrupt(bytes);
    l.inbox.emplace_back(now + std::chrono::milliseconds(faults_.delay_ms), std::move(bytes));
  }
  std::vector<Frame> replies;
  while (!l.inbox.empty() && l.inbox.front().first <= now) {
    l.decoder.push(l.inbox.front().second, [&](const Frame& f) {
      if (b == BoardKind::mcm) {
        mcm_.on_frame(f, now, replies);
      } else {
        scm_.on_frame(f, now, replies);
      }
    });
    l.inbox.pop_front();
  }
  for (const auto& f : replies) send(l, f, now);
  while (!l.outbox.empty() && l.outbox.front().first <= now) {
    if (!dead) {
      const auto& bytes = l.outbox.front().second;
      // A full pty buffer (no reader) drops the frame, as a UART would.
      if (hal::serial::write_no_sigpipe(l.fd.get(), bytes.data(), bytes.size()) < 0) {
        // EAGAIN / EIO: the frame is lost, as on a real line.
      }
    }
    l.outbox.pop_front();
  }
}

void BoardEmulator::pump(common::Duration now) {
  if (!started_) {
    started_ = true;
    last_physics_ = now;
    next_feedback_ = now;
    next_sensors_ = now;
    next_status_ = now;
  }
  const bool dead = silent(now);
  if (dead != was_silent_) event(now, dead ? "silence_start" : "silence_end");
  was_silent_ = dead;

  service(mcm_line_, BoardKind::mcm, now);
  service(scm_line_, BoardKind::scm, now);

  if (mcm_.tick(now)) {
    event(now, "watchdog_stop");
    send(mcm_line_, mcm_.status(rx_bad_frames(BoardKind::mcm)), now);  // STATUS at once on a change
  }
  // The SCM's relay cuts the MCM's motor supply.
  mcm_.set_power_cut(scm_.estop_latched());
  if (now - last_physics_ >= 5ms) {
    plant_.step(now - last_physics_, mcm_.effective_setpoint_rad_s());
    last_physics_ = now;
    const ScmInputs in = plant_.sensors();
    const bool was_latched = scm_.estop_latched();
    const std::uint8_t old_bumpers = last_bumpers_;
    scm_.update_inputs(in);
    last_bumpers_ = in.bumper_bits;
    if (!was_latched && scm_.estop_latched()) event(now, "estop_latched");
    if (was_latched != scm_.estop_latched() || old_bumpers != in.bumper_bits) {
      std::vector<Frame> frames;
      scm_.sensor_frames(frames);
      send(scm_line_, frames.back(), now);  // SAFETY at once on any change
    }
    bus_.set_time(now);
    bus_.feed(compass_chip_, [&](hal::i2c::SimCmps& c) {
      c.set_bearing_deg(std::fmod(360.0 - in.compass_heading_deg, 360.0));
    });
    if (in.power.present) {
      bus_.feed(power_chip_, [&](hal::i2c::SimIna226& c) {
        c.set(in.power.voltage_v.value_or(0.0), in.power.current_a.value_or(0.0));
      });
    }
    const std::size_t mid = in.sonar_count > 3 ? 3 : in.sonar_count / 2;
    bus_.feed(ranger_chip_, [&](hal::i2c::SimSrf08& r) {
      r.set_range_m(in.sonar_count > 0 && in.sonar_range_m[mid] < in.sonar_max_range_m ? in.sonar_range_m[mid] : 0.0);
    });
  }
  if (now >= next_feedback_) {
    send(mcm_line_, mcm_.feedback(now, plant_.encoder_ticks(), plant_.wheel_speed_rad_s()), now);
    next_feedback_ += 20ms;
    if (next_feedback_ < now) next_feedback_ = now + 20ms;
  }
  if (now >= next_sensors_) {
    std::vector<Frame> frames;
    scm_.sensor_frames(frames);
    for (const auto& f : frames) send(scm_line_, f, now);
    next_sensors_ += 50ms;
    if (next_sensors_ < now) next_sensors_ = now + 50ms;
  }
  if (now >= next_status_) {
    send(mcm_line_, mcm_.status(rx_bad_frames(BoardKind::mcm)), now);
    send(scm_line_, scm_.status(rx_bad_frames(BoardKind::scm)), now);
    if (auto power = scm_.power_status()) send(scm_line_, *power, now);
    next_status_ += 100ms;
    if (next_status_ < now) next_status_ = now + 100ms;
  }
  // Flush what became due during this pass.
  service(mcm_line_, BoardKind::mcm, now);
  service(scm_line_, BoardKind::scm, now);
}

}  // namespace board_emu

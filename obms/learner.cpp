#include "obms/learner.hpp"

#include "common/diff_drive.hpp"

#include <algorithm>
#include <cmath>

namespace obms {

std::size_t physical_inputs(const hal::SensorFrame& frame, bool with_compass, std::span<double> out,
                            double compass_reference_deg) noexcept {
  std::size_t n = 0;
  for (std::size_t i = 0; i < frame.sonar_count && i < hal::kMaxSonars && n < out.size(); ++i) {
    out[n++] = frame.sonar_range_m[i];
  }
  if (with_compass && n < out.size()) out[n++] = frame.compass_heading_deg - compass_reference_deg;
  return n;
}

const char* compass_channel_name(bool from_start) noexcept {
  return from_start ? "compass_from_start_deg" : "compass_deg";
}

nlohmann::json compass_reference_json(const LearningConfig& config) {
  if (!config.compass) return nullptr;
  return config.compass_from_start ? "start" : "world";
}

hal::WheelCommand body_to_wheels(double linear_m_s, double angular_rad_s, double wheel_radius_m,
                                 double wheel_base_m) noexcept {
  const auto w = common::diff_drive::wheel_speeds({linear_m_s, angular_rad_s}, {wheel_radius_m, wheel_base_m});
  return {w[0], w[1]};
}

std::array<double, 2> wheels_to_body(const hal::WheelCommand& wheels, double wheel_radius_m,
                                     double wheel_base_m) noexcept {
  const auto t = common::diff_drive::body_twist(wheels.left_rad_s, wheels.right_rad_s, {wheel_radius_m, wheel_base_m});
  return {t.linear_m_s, t.angular_rad_s};
}

learn::Normalization Learner::make_normalization(const hal::RobotDescription& robot, const LearningConfig& config,
                                                 double max_wheel_speed_rad_s) {
  learn::Normalization n;
  for (std::size_t i = 0; i < robot.sonars.size() && i < hal::kMaxSonars; ++i) {
    const auto& s = robot.sonars[i];
    // A horizon below the sonar's reach scales the near ranges finer and
    // reads everything beyond as "far": how far the next wall is past the
    // horizon differs from world to world and says nothing about what to do.
    double far = s.max_range_m;
    if (config.sonar_horizon_m > 0.0) far = std::min(far, std::max(config.sonar_horizon_m, s.min_range_m + 0.05));
    (void)n.add_input(learn::InputChannel{"sonar_" + std::to_string(i) + "_m", learn::Encoding::linear,
                                          learn::Range{s.min_range_m, far}});
  }
  if (config.compass) {
    (void)n.add_input(learn::InputChannel{
        compass_channel_name(config.compass_from_start), config.compass_sincos ? learn::Encoding::angle_sincos : learn::Encoding::angle_raw, {}});
  }
  if (config.progress_m > 0.0) {
    (void)n.add_input(learn::InputChannel{"distance_driven_m", learn::Encoding::linear, learn::Range{0.0, config.progress_m}});
  }
  (void)n.add_output(learn::OutputChannel{"wheel_left_rad_s", {-max_wheel_speed_rad_s, max_wheel_speed_rad_s}});
  (void)n.add_output(learn::OutputChannel{"wheel_right_rad_s", {-max_wheel_speed_rad_s, max_wheel_speed_rad_s}});
  // 0 driving, 1 held still: the network's -1 and +1, so the threshold 0.5
  // is the middle of its range.
  if (config.stop_output) (void)n.add_output(learn::OutputChannel{kStopChannel, {0.0, 1.0}});
  return n;
}

common::Result<learn::Mirror> Learner::mirror_for(const hal::RobotDescription& robot, const LearningConfig& config) {
  if (!config.mirror) return learn::Mirror{};
  learn::Mirror m;
  const std::size_t n = std::min(robot.sonars.size(), hal::kMaxSonars);
  for (std::size_t i = 0; i < n; ++i) {
    std::size_t partner = n;
    for (std::size_t j = 0; j < n; ++j) {
      const auto& a = robot.sonars[i];
      const auto& b = robot.sonars[j];
      if (std::abs(a.angle_deg + b.angle_deg) < 1e-6 && a.min_range_m == b.min_range_m &&
          a.max_range_m == b.max_range_m) {
        partner = j;
      }
    }
    if (partner == n) {
      return common::fail("bad_config", "learning.mirror: sonar " + std::to_string(i) + " at " +
                                            std::to_string(robot.sonars[i].angle_deg) +
                                            " deg has no partner at the mirrored angle with the same range; the "
                                            "sonar ring is not symmetric, so demonstrations cannot be mirrored");
    }
    m.inputs.push_back(static_cast<std::uint32_t>(partner));
  }
  if (config.compass) {
    // The mirrored demonstration is the one driven in the world reflected
    // about its x axis, where heading a reads -a: the raw angle and the sine
    // change sign, the cosine stays (learn/README.md, "Mirrored
    // demonstrations"). The compass inputs follow the sonars.
    const auto compass = static_cast<std::uint32_t>(n);
    m.inputs.push_back(compass);
    if (config.compass_sincos) m.inputs.push_back(compass + 1);
    m.negate_inputs = {compass};
  }
  // The distance driven is the same in the mirrored demonstration.
  if (config.progress_m > 0.0) m.inputs.push_back(static_cast<std::uint32_t>(m.inputs.size()));
  m.outputs = {1, 0};  // left wheel <-> right wheel
  if (config.stop_output) m.outputs.push_back(2);  // holding still is holding still
  return m;
}

Learner::Learner(const hal::RobotDescription& robot, const LearningConfig& config, double max_wheel_speed_rad_s)
    : with_compass_(config.compass),
      compass_from_start_(config.compass && config.compass_from_start),
      with_progress_(config.progress_m > 0.0),
      with_stop_(config.stop_output),
      stop_threshold_(config.stop_threshold),
      stop_neutral_rad_s_(config.stop_neutral_rad_s),
      stop_neighbours_(std::min(config.stop_neighbours, kMaxStopNeighbours)),
      wheel_radius_m_(robot.wheel_radius_m),
      params_(config.ran),
      reserve_units_(config.reserve_units),
      normalization_(make_normalization(robot, config, max_wheel_speed_rad_s)),
      // An impossible mirror is refused at start-up (Daemon::start); here it is just off.
      mirror_([&] {
        auto m = mirror_for(robot, config);
        return m ? *m : learn::Mirror{};
      }()),
      model_(fresh()) {}

common::Result<learn::ConsolidateInfo> Learner::consolidate() { return model_.network.consolidate(); }

learn::Model Learner::fresh() const {
  learn::Model m{learn::Ran(normalization_.network_input_dim(), normalization_.output_dim(), params_), normalization_, nlohmann::json::object(),
                 mirror_};
  m.network.reserve(reserve_units_);
  return m;
}

void Learner::latch_reference(const hal::SensorFrame& frame) noexcept {
  // A non-finite heading cannot be a reference: the next frame tries again
  // (this one is refused by normalised_inputs anyway).
  if (!reference_pending_ || !std::isfinite(frame.compass_heading_deg)) return;
  reference_deg_ = frame.compass_heading_deg;
  reference_pending_ = false;
  ++references_;
}

void Learner::integrate_distance(const hal::SensorFrame& frame) noexcept {
  if (!with_progress_) return;
  if (distance_t_.count() >= 0 && frame.t > distance_t_) {
    const double v = 0.5 * (frame.wheel_speed_rad_s[0] + frame.wheel_speed_rad_s[1]) * wheel_radius_m_;
    const double dt = common::to_seconds(frame.t - distance_t_);
    if (std::isfinite(v) && dt < 1.0) distance_m_ += std::abs(v) * dt;  // a gap of a second or more is no drive
  }
  distance_t_ = frame.t;
}

std::size_t Learner::normalised_inputs(const hal::SensorFrame& frame, std::span<double> out) const noexcept {
  std::array<double, kMaxInputs> phys{};
  // A run that has begun without its reference yet reads this frame as its
  // start (heading 0), as predict()/learn() will.
  const double reference_deg =
      reference_pending_ && std::isfinite(frame.compass_heading_deg) ? frame.compass_heading_deg : reference_deg_;
  std::size_t n = physical_inputs(frame, with_compass_, phys, reference_deg);
  if (with_progress_ && n < phys.size()) phys[n++] = distance_m_;
  if (n != normalization_.physical_input_dim() || out.size() < normalization_.network_input_dim()) return 0;
  if (!normalization_.encode_inputs(std::span<const double>(phys.data(), n),
                                    out.first(normalization_.network_input_dim()))) {
    return 0;
  }
  return normalization_.network_input_dim();
}

bool Learner::predict(const hal::SensorFrame& frame, std::array<double, 2>& out_rad_s) noexcept {
  std::array<double, kMaxInputs + 1> x{};
  out_rad_s = {0.0, 0.0};
  latch_reference(frame);
  const std::size_t d = normalised_inputs(frame, x);
  if (d == 0) return false;
  std::array<double, 3> y{};
  const std::size_t k = normalization_.output_dim();
  model_.network.predict(std::span<const double>(x.data(), d), std::span<double>(y.data(), k));
  std::array<double, 3> phys{};
  if (!normalization_.decode_outputs(std::span<const double>(y.data(), k), std::span<double>(phys.data(), k)))
    return false;
  if (with_stop_) {
    stop_value_ = stop_neighbours_ > 0 ? stop_vote(std::span<const double>(x.data(), d)) : phys[2];
    // Latched until the next run begins: the task has ended where the
    // person stopped, and a vote that flickers with the sonar noise would
    // otherwise creep the robot on (measured: "stuck" trials).
    stop_engaged_ = stop_engaged_ || stop_value_ > stop_threshold_;
    // The switch: the wheel outputs blend the held-still samples into a
    // slower drive; the stop output crossing its threshold stops the robot.
    if (stop_engaged_) phys[0] = phys[1] = 0.0;
  }
  out_rad_s = {phys[0], phys[1]};
  return true;
}

bool Learner::learn(const hal::SensorFrame& frame, const hal::WheelCommand& target, learn::StepInfo& info) noexcept {
  std::array<double, kMaxInputs + 1> x{};
  latch_reference(frame);
  const std::size_t d = normalised_inputs(frame, x);
  if (d == 0) return false;
  const std::array<double, 3> phys{target.left_rad_s, target.right_rad_s,
                                   stop_target(target, stop_neutral_rad_s_)};
  std::array<double, 3> y{};
  const std::size_t k = normalization_.output_dim();
  if (!normalization_.encode_outputs(std::span<const double>(phys.data(), k), std::span<double>(y.data(), k)))
    return false;
  info = learn::train(model_, std::span<const double>(x.data(), d), std::span<const double>(y.data(), k));
  return true;
}

double Learner::stop_vote(std::span<const double> x) const noexcept {
  const auto& net = model_.network;
  const std::size_t n = net.kept_samples();
  const std::size_t dim = net.input_dim();
  const std::size_t k = std::min(stop_neighbours_, n);
  if (k == 0 || x.size() != dim || net.output_dim() < 3) return 0.0;
  // The k nearest so far, sorted by distance (insertion into a fixed array:
  // no allocation on the control thread).
  std::array<double, kMaxStopNeighbours> best_d2{};
  std::array<bool, kMaxStopNeighbours> best_stop{};
  std::size_t filled = 0;
  for (std::size_t i = 0; i < n; ++i) {
    const double* s = net.kept_sample(i);
    double d2 = 0.0;
    for (std::size_t j = 0; j < dim; ++j) {
      const double diff = x[j] - s[j];
      d2 += diff * diff;
    }
    if (filled == k && d2 >= best_d2[k - 1]) continue;
    std::size_t pos = filled < k ? filled++ : k - 1;
    while (pos > 0 && best_d2[pos - 1] > d2) {
      best_d2[pos] = best_d2[pos - 1];
      best_stop[pos] = best_stop[pos - 1];
      --pos;
    }
    best_d2[pos] = d2;
    best_stop[pos] = s[dim + 2] > 0.0;  // the stop target: +1 held still, -1 driving
  }
  std::size_t stops = 0;
  for (std::size_t i = 0; i < filled; ++i) stops += best_stop[i] ? 1 : 0;
  return static_cast<double>(stops) / static_cast<double>(filled);
}

double stop_target(const hal::WheelCommand& taught, double neutral_rad_s) noexcept {
  return std::abs(taught.left_rad_s) <= neutral_rad_s && std::abs(taught.right_rad_s) <= neutral_rad_s ? 1.0 : 0.0;
}

void Learner::reset() {
  model_ = fresh();
  stop_value_ = 0.0;
  stop_engaged_ = false;
}

common::Result<void> Learner::save(const std::filesystem::path& path, const nlohmann::json& meta) const {
  learn::Model copy = model_;
  copy.meta = meta;
  return learn::save_model(copy, path);
}

common::Result<learn::Model> Learner::read_model(const std::filesystem::path& path) {
  auto m = learn::load_model(path);
  if (!m) {
    if (m.error().code == "io") return common::Error{"model_io", m.error().message};
    return common::Error{"bad_model", m.error().message};
  }
  return std::move(m).value();
}

common::Result<void> Learner::adopt(learn::Model model, const std::string& where) {
  if (!(model.normalization == normalization_)) {
    return common::fail("bad_model", where + ": its inputs/outputs (" +
                                         std::to_string(model.normalization.physical_input_dim()) +
                                         " inputs) do not match this robot's learner (" +
                                         std::to_string(normalization_.physical_input_dim()) + " inputs, " +
                                         input_kind() + ", compass input \"" +
                                         (with_compass_ ? compass_channel_name(compass_from_start_) : "none") +
                                         "\"); check [learning] inputs, compass_encoding, compass_reference and the "
                                         "sonar ranges");
  }
  model_ = std::move(model);
  model_.network.reserve(reserve_units_);
  return {};
}

common::Result<void> Learner::load(const std::filesystem::path& path) {
  auto m = read_model(path);
  if (!m) return m.error();
  return adopt(std::move(m).value(), path.string());
}

}  // namespace obms

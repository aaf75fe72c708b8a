#pragma once
// The learner as modes use it: the RAN network with this robot's scaling
// (sonar ranges from the sonar specs, compass raw or sin/cos, wheel speeds
// from the speed limit), fed straight from SensorFrames. Owned by the control
// thread; predict()/learn() never allocate (units are reserved up front).

#include <array>
#include <filesystem>
#include <string>

#include "common/result.hpp"
#include "hal/robot.hpp"
#include "learn/model.hpp"
#include "obms/config.hpp"

namespace obms {

/// Largest physical input vector (all sonars + compass).
inline constexpr std::size_t kMaxInputs = hal::kMaxSonars + 2;

/// Physical input vector of a frame: sonar ranges [m] in description order,
/// then (with_compass) the compass heading [deg] minus compass_reference_deg
/// (the normalisation wraps it to [-180, 180)). Returns its length.
std::size_t physical_inputs(const hal::SensorFrame& frame, bool with_compass, std::span<double> out,
                            double compass_reference_deg = 0.0) noexcept;

/// Name of the compass input channel: "compass_deg" (from the world's
/// north, the paper's) or "compass_from_start_deg" (from the heading where
/// the run began, [learning] compass_reference = "start").
[[nodiscard]] const char* compass_channel_name(bool from_start) noexcept;

/// The model object's compass_reference ([learning] compass_reference):
/// "world" or "start" with a compass input, null without one.
[[nodiscard]] nlohmann::json compass_reference_json(const LearningConfig& config);

/// Diff drive: body velocities [m/s, rad/s] -> wheel angular velocities [rad/s].
[[nodiscard]] hal::WheelCommand body_to_wheels(double linear_m_s, double angular_rad_s, double wheel_radius_m,
                                               double wheel_base_m) noexcept;
/// Diff drive: wheel angular velocities [rad/s] -> {linear [m/s], angular [rad/s]}.
[[nodiscard]] std::array<double, 2> wheels_to_body(const hal::WheelCommand& wheels, double wheel_radius_m,
                                                   double wheel_base_m) noexcept;

/// Name of the stop output channel ([learning] stop_output).
inline constexpr const char* kStopChannel = "stop";

/// The stop output's target for a taught wheel command: 1 when both wheels
/// are within neutral_rad_s of 0 (the operator holds the robot still), else 0.
[[nodiscard]] double stop_target(const hal::WheelCommand& taught, double neutral_rad_s) noexcept;

class Learner {
 public:
  /// A fresh network for this robot: inputs = sonars (+ compass), outputs =
  /// left/right wheel speed on [-max_wheel_speed_rad_s, +max_wheel_speed_rad_s].
  Learner(const hal::RobotDescription& robot, const LearningConfig& config, double max_wheel_speed_rad_s);

  /// The normalised input vector the network sees for this frame (the
  /// "normalised sensor vector" of the mode library). Returns its length;
  /// 0 when a reading is not finite.
  std::size_t normalised_inputs(const hal::SensorFrame& frame, std::span<double> out) const noexcept;
  /// Network output for the frame, decoded to wheel speeds [rad/s]; false
  /// when the frame has non-finite readings (out then zero). With the stop
  /// output, wheels are 0 while it exceeds [learning] stop_threshold.
  bool predict(const hal::SensorFrame& frame, std::array<double, 2>& out_rad_s) noexcept;
  /// One training observation: the frame and the wheel command [rad/s] the
  /// operator gave. Returns what the network did; false when not finite.
  bool learn(const hal::SensorFrame& frame, const hal::WheelCommand& target, learn::StepInfo& info) noexcept;

  /// Refits the output layer over the kept samples (learn::Ran::consolidate).
  [[nodiscard]] common::Result<learn::ConsolidateInfo> consolidate();
  /// The mirror map for this robot, or an error naming why it cannot mirror
  /// (a compass input, or sonars not symmetric about the robot's axis).
  [[nodiscard]] static common::Result<learn::Mirror> mirror_for(const hal::RobotDescription& robot,
                                                                const LearningConfig& config);

  /// A run begins (the robot leaves a mode that holds still for teleop or
  /// autonomous): with compass_reference = "start" the run's first frame
  /// (run_frame()) sets the heading the compass input is measured from.
  /// Without it this does nothing.
  /// It also starts the distance driven ([learning] progress_m) from 0.
  void begin_run() noexcept {
    reference_pending_ = compass_from_start_;
    distance_m_ = 0.0;
    distance_t_ = common::Duration{-1};
    stop_engaged_ = false;
  }
  /// Every frame read while a moving mode runs, before the mode's step (the
  /// supervisor): the first one after begin_run() with a finite heading
  /// becomes the reference. predict() and learn() do the same, for a
  /// learner used without a supervisor.
  /// It also integrates the distance driven.
  void run_frame(const hal::SensorFrame& frame) noexcept {
    latch_reference(frame);
    integrate_distance(frame);
  }
  /// [m] distance driven since begin_run() (the progress input's value).
  [[nodiscard]] double distance_m() const noexcept { return distance_m_; }
  /// [deg] the heading the compass input is measured from (0 unless
  /// compass_reference = "start").
  [[nodiscard]] double compass_reference_deg() const noexcept { return reference_deg_; }
  /// Counts the references set so far, so the store records each one
  /// (obms/control/recording.cpp) and retraining measures from the same.
  [[nodiscard]] std::uint64_t compass_references() const noexcept { return references_; }

  /// Forgets everything (fresh network, same scaling).
  void reset();
  /// Writes the model (atomically) to path.
  [[nodiscard]] common::Result<void> save(const std::filesystem::path& path, const nlohmann::json& meta) const;
  /// Loads a model; it must have this robot's input/output scaling ("bad_model" otherwise).
  [[nodiscard]] common::Result<void> load(const std::filesystem::path& path);
  /// Reads and parses a model file without touching the learner (any
  /// thread: the worker reads, the control thread adopts). Errors:
  /// model_io (the file), bad_model (its content).
  [[nodiscard]] static common::Result<learn::Model> read_model(const std::filesystem::path& path);
  /// Takes a model read by read_model() (or trained elsewhere); it must have
  /// this robot's scaling ("bad_model" naming `where` otherwise).
  [[nodiscard]] common::Result<void> adopt(learn::Model model, const std::string& where);

  /// With [learning] stop_output: the last predict()'s stop value [0 driving,
  /// 1 held still] (the network's stop output, or the neighbours' vote with
  /// stop_neighbours > 0) and whether it commanded the wheels to 0.
  [[nodiscard]] bool has_stop_output() const noexcept { return with_stop_; }
  [[nodiscard]] double stop_value() const noexcept { return stop_value_; }
  [[nodiscard]] bool stop_engaged() const noexcept { return stop_engaged_; }

  [[nodiscard]] std::size_t units() const noexcept { return model_.network.units(); }
  [[nodiscard]] std::uint64_t observations() const noexcept { return model_.network.observations(); }
  /// Observations that trained the network (sample selection skips the rest).
  [[nodiscard]] std::uint64_t samples_used() const noexcept { return model_.network.selected(); }
  [[nodiscard]] std::size_t network_inputs() const noexcept { return model_.network.input_dim(); }
  /// "sonar" or "sonar+compass".
  [[nodiscard]] const char* input_kind() const noexcept { return with_compass_ ? "sonar+compass" : "sonar"; }
  /// The model (for the store's snapshots).
  [[nodiscard]] const learn::Model& model() const noexcept { return model_; }

 private:
  static learn::Normalization make_normalization(const hal::RobotDescription& robot, const LearningConfig& config,
                                                 double max_wheel_speed_rad_s);
  learn::Model fresh() const;
  /// The held-still fraction among the stop_neighbours_ kept samples nearest
  /// to x (normalised inputs); 0 without kept samples.
  double stop_vote(std::span<const double> x) const noexcept;
  /// Takes this frame's heading as the reference when a run has just begun.
  void latch_reference(const hal::SensorFrame& frame) noexcept;
  /// Adds |v| dt since the last frame to distance_m_ (progress input on).
  void integrate_distance(const hal::SensorFrame& frame) noexcept;

  bool with_compass_;
  bool compass_from_start_;
  bool reference_pending_ = false;
  double reference_deg_ = 0.0;
  std::uint64_t references_ = 0;
  bool with_progress_ = false;
  bool with_stop_ = false;
  double stop_threshold_ = 0.5;
  double stop_neutral_rad_s_ = 0.05;
  std::size_t stop_neighbours_ = 0;
  double stop_value_ = 0.0;
  bool stop_engaged_ = false;
  double wheel_radius_m_ = 0.0;
  double distance_m_ = 0.0;
  common::Duration distance_t_{-1};  // frame time of the last integration; < 0: none yet
  learn::RanParams params_;
  std::size_t reserve_units_;
  learn::Normalization normalization_;
  learn::Mirror mirror_;
  learn::Model model_;
};

}  // namespace obms

#pragma once
// The robot's energy system: a battery pack and the power its loads draw
// (sim/README.md, "Battery"). Pure and deterministic like the rest of sim/.
//
// Chemistry: lithium iron phosphate (LiFePO4), 8 cells in series (25.6 V
// nominal, the 24 V class the motor drivers of a robot this size take).
// Chosen because it is the chemistry that cannot run away thermally when
// crushed or overcharged (a 40 kg robot among people), lasts thousands of
// cycles, and is what mobile-robot packs of this size are built from today.
// Its curve is flat: between 20 % and 90 % the resting voltage moves by
// about 0.1 V per cell, so the charge cannot be read from the voltage; the
// model (like a real pack's fuel gauge) counts charge (coulomb counting) and
// the voltage follows from the charge, the current and the pack resistance.
//
// Not modelled: the sag's effect on the motors (the motor driver regulates
// the duty; the dynamics do not depend on the battery, so every committed
// trace reproduces), recovery after rest, ageing, capacity versus
// temperature or rate (Peukert: small for LiFePO4 at these rates).

#include <cstdint>

namespace sim {

/// The pack and the robot's electrical loads.
struct BatteryOptions {
  bool enabled = true;                 ///< false: no battery (present = false)
  std::uint32_t cells_in_series = 8;   ///< LiFePO4 cells in series
  double capacity_ah = 2.5;            ///< [A h] rated capacity (8S1P of 2.5 A h 26650 cells, 64 W h)
  double initial_charge_fraction = 1.0;  ///< [1] state of charge at creation
  double internal_resistance_ohm = 0.08;  ///< [ohm] whole pack: 8 cells of about 8 mOhm, bus bars, fuse
  /// [W] what the robot draws with the motors still: onboard PC, the two
  /// boards, sonars, compass, radio link.
  double base_load_w = 40.0;
  /// [1] motor driver and gearbox efficiency from battery to wheel shaft
  /// (the mechanical power is divided by it).
  double drive_efficiency = 0.7;
  /// [W per (N m)^2] copper loss of one motor per squared wheel torque: the
  /// heat the winding makes when it holds torque (also at standstill).
  double copper_loss_w_per_nm2 = 2.0;
  double ambient_c = 25.0;             ///< [degC] air around the pack
  double heat_capacity_j_per_k = 600.0;  ///< [J/K] pack mass x specific heat (8 cells of 76 g, about 1 J/(g K))
  double cooling_w_per_k = 0.5;        ///< [W/K] heat the pack's case loses per kelvin above ambient
};

/// Resting (open-circuit) voltage of one LiFePO4 cell at `charge_fraction`
/// in [0, 1] (clamped): the typical curve of a 26650 cell at 25 degC,
/// interpolated linearly between tabulated points [V].
[[nodiscard]] double lifepo4_cell_ocv_v(double charge_fraction) noexcept;
/// The inverse on the tabulated curve: the charge fraction at resting cell
/// voltage `cell_v` (clamped to [0, 1]). Ambiguous on the flat part; a gauge
/// uses it only at start-up, when the pack has rested.
[[nodiscard]] double lifepo4_charge_from_ocv(double cell_v) noexcept;

/// What the pack shows, as of the last step.
struct BatteryReading {
  double voltage_v = 0.0;        ///< [V] at the terminals, under load
  double current_a = 0.0;        ///< [A] out of the pack (discharge positive)
  double charge_fraction = 0.0;  ///< [1] remaining charge / rated capacity
  double temperature_c = 0.0;    ///< [degC] pack temperature
  double power_w = 0.0;          ///< [W] drawn by the loads
  double drawn_ah = 0.0;         ///< [A h] taken out since creation
};

/// A pack discharging into a load. Deterministic, no allocation.
class Battery {
 public:
  explicit Battery(const BatteryOptions& options) noexcept;
  /// Draws `load_w` (>= 0; negative or non-finite reads as 0) for `dt_s`.
  /// The current solves P = (E - I R) I for the pack's resting voltage E;
  /// a load beyond E^2 / 4R (the most the pack can give) is limited there.
  void step(double dt_s, double load_w) noexcept;
  [[nodiscard]] const BatteryReading& reading() const noexcept { return reading_; }
  [[nodiscard]] const BatteryOptions& options() const noexcept { return options_; }
  /// [V] resting pack voltage at the current charge.
  [[nodiscard]] double open_circuit_v() const noexcept;
  /// Sets the charge (a swap or a charge between runs), clamped to [0, 1].
  void set_charge_fraction(double fraction) noexcept;

 private:
  BatteryOptions options_;
  double charge_as_ = 0.0;  // [A s] remaining
  BatteryReading reading_;
};

/// [W] electrical power one drive motor takes for wheel torque `torque_nm`
/// at wheel speed `speed_rad_s`: the mechanical power it delivers through
/// the driver and gearbox (braking returns nothing: the driver shorts the
/// winding) plus the copper loss of holding the torque.
[[nodiscard]] double motor_power_w(const BatteryOptions& options, double torque_nm, double speed_rad_s) noexcept;

}  // namespace sim

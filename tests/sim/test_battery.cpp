// The simulator's battery (sim/battery.hpp): the LiFePO4 curve, coulomb
// counting, the sag under load, and the simulation's loads.
#include <gtest/gtest.h>

#include <cmath>

#include "sim/battery.hpp"
#include "sim/simulation.hpp"

namespace sim {
namespace {

TEST(BatteryCurve, IsMonotonicWithTheKneeAndThePlateau) {
  double prev = 0.0;
  for (int i = 0; i <= 100; ++i) {
    const double v = lifepo4_cell_ocv_v(i / 100.0);
    EXPECT_GE(v, prev) << i;
    prev = v;
  }
  EXPECT_DOUBLE_EQ(lifepo4_cell_ocv_v(0.0), 2.50);
  EXPECT_DOUBLE_EQ(lifepo4_cell_ocv_v(1.0), 3.45);
  EXPECT_DOUBLE_EQ(lifepo4_cell_ocv_v(0.5), 3.30);
  // The plateau: 20 % to 90 % spans only 0.10 V per cell.
  EXPECT_NEAR(lifepo4_cell_ocv_v(0.9) - lifepo4_cell_ocv_v(0.2), 0.10, 1e-12);
  // Clamped outside [0, 1], and NaN reads as empty.
  EXPECT_DOUBLE_EQ(lifepo4_cell_ocv_v(2.0), 3.45);
  EXPECT_DOUBLE_EQ(lifepo4_cell_ocv_v(std::nan("")), 2.50);
  for (double s : {0.01, 0.07, 0.35, 0.93, 0.995}) EXPECT_NEAR(lifepo4_charge_from_ocv(lifepo4_cell_ocv_v(s)), s, 1e-12);
}

TEST(Battery, CountsChargeAndSagsUnderLoad) {
  BatteryOptions o;
  o.capacity_ah = 2.0;
  o.internal_resistance_ohm = 0.0;
  Battery b(o);
  // Full pack: E = 8 x 3.45 = 27.6 V. 27.6 W for one second is 1 A.
  b.step(1.0, 27.6);
  EXPECT_NEAR(b.reading().current_a, 1.0, 1e-12);
  EXPECT_NEAR(b.reading().voltage_v, 27.6, 1e-12);
  EXPECT_NEAR(b.reading().drawn_ah, 1.0 / 3600.0, 1e-15);
  EXPECT_NEAR(b.reading().charge_fraction, 1.0 - 1.0 / 7200.0, 1e-12);

  o.internal_resistance_ohm = 0.1;
  o.initial_charge_fraction = 0.5;
  Battery r(o);
  // E = 8 x 3.30 = 26.4 V; P = (E - I R) I at 50 W: I = (E - sqrt(E^2 - 4 R P)) / 2R.
  const double e = 26.4;
  const double i = (e - std::sqrt(e * e - 4.0 * 0.1 * 50.0)) / 0.2;
  r.step(0.001, 50.0);
  EXPECT_NEAR(r.reading().current_a, i, 1e-9);
  EXPECT_NEAR(r.reading().voltage_v, e - i * 0.1, 1e-9);
  EXPECT_NEAR(r.reading().power_w, 50.0, 1e-6);
  EXPECT_GT(r.reading().temperature_c, o.ambient_c);  // I^2 R heats the pack
}

TEST(Battery, MotorPowerCountsShaftWorkAndCopperLoss) {
  BatteryOptions o;  // efficiency 0.7, copper loss 2 W per (N m)^2
  EXPECT_NEAR(motor_power_w(o, 1.0, 7.0), 7.0 / 0.7 + 2.0, 1e-12);
  // Braking (torque against the motion) returns nothing, the copper still heats.
  EXPECT_NEAR(motor_power_w(o, -1.0, 7.0), 2.0, 1e-12);
  EXPECT_EQ(motor_power_w(o, std::nan(""), 1.0), 0.0);
}

World open_floor() {
  World w;
  w.name = "open";
  w.walls = {{{-10, -10}, {10, -10}}, {{10, -10}, {10, 10}}, {{10, 10}, {-10, 10}}, {{-10, 10}, {-10, -10}}};
  w.starts = {Pose{0.0, 0.0, 0.0}};
  w.route = {{0, 0}, {5, 0}};
  w.goal = Goal{{5, 0}, 0.5};
  return w;
}

TEST(SimulationBattery, BaseLoadAtRestMoreWhenDriving) {
  auto s = Simulation::create(open_floor(), BodySpec{}, SimOptions{}, 1);
  ASSERT_TRUE(s.ok());
  s->advance_to(common::from_seconds(1.0));
  const auto rest = s->sensors().battery;
  ASSERT_TRUE(s->sensors().battery_present);
  // 40 W base load from a full 8S pack (about 27.6 V): about 1.45 A.
  EXPECT_NEAR(rest.power_w, 40.0, 1e-6);
  EXPECT_NEAR(rest.current_a, 40.0 / rest.voltage_v, 1e-9);
  s->advance_to(common::from_seconds(2.0));
  const double rest_ah = s->sensors().battery.drawn_ah - rest.drawn_ah;  // one second at rest
  s->set_motor_power(true);
  s->set_wheel_setpoints(4.0, 4.0);
  s->advance_to(common::from_seconds(4.0));
  const double before_ah = s->sensors().battery.drawn_ah;
  s->advance_to(common::from_seconds(5.0));  // one second cruising at 0.32 m/s
  const auto driving = s->sensors().battery;
  // Rolling resistance (0.015 x 392 N = 5.9 N) at 0.32 m/s is 1.9 W at the
  // wheels, 2.7 W through the drive (efficiency 0.7), plus a little copper
  // loss: about 7 % over the base load. (One substep's power varies with
  // the PID's duty; the charge drawn over a second does not.)
  EXPECT_GT(driving.drawn_ah - before_ah, 1.05 * rest_ah);
  EXPECT_LT(driving.drawn_ah - before_ah, 1.10 * rest_ah);
  EXPECT_LT(driving.charge_fraction, rest.charge_fraction);
  // Moving the robot by hand does not charge it.
  ASSERT_TRUE(s->place(Pose{1.0, 1.0, 0.0}).ok());
  EXPECT_EQ(s->sensors().battery.charge_fraction, driving.charge_fraction);
  s->set_battery_charge(0.3);
  EXPECT_DOUBLE_EQ(s->sensors().battery.charge_fraction, 0.3);
}

TEST(SimulationBattery, DisabledMeansNotPresentAndBadOptionsNameTheField) {
  SimOptions o;
  o.battery.enabled = false;
  auto s = Simulation::create(open_floor(), BodySpec{}, o, 1);
  ASSERT_TRUE(s.ok());
  s->advance_to(common::from_seconds(0.1));
  EXPECT_FALSE(s->sensors().battery_present);
  o.battery.enabled = true;
  o.battery.capacity_ah = 0.0;
  auto bad = Simulation::create(open_floor(), BodySpec{}, o, 1);
  ASSERT_FALSE(bad.ok());
  EXPECT_NE(bad.error().message.find("sim.battery.capacity_ah"), std::string::npos) << bad.error().message;
}

}  // namespace
}  // namespace sim

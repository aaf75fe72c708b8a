// I2C: argument building for I2C_RDWR, the SRF08 and CMPS drivers against
// the simulated bus's chip models, the polling state machine on explicit
// time, and chips fed by sim::Simulation.
#include <gtest/gtest.h>

#include <cmath>

#include "hal/boards/i2c_sensors.hpp"
#include "hal/i2c/devices.hpp"
#include "hal/i2c/linux_bus.hpp"
#include "hal/i2c/sim_bus.hpp"
#include "sim/simulation.hpp"

using namespace hal::i2c;
using namespace std::chrono_literals;

TEST(LinuxI2c, RegisterReadBuildsAWriteThenARepeatedStartRead) {
  const std::array<std::uint8_t, 1> send{0x02};
  std::array<std::uint8_t, 2> recv{};
  std::array<i2c_msg, 2> msgs{};
  ASSERT_EQ(build_rdwr(0x70, send, recv, msgs), 2U);
  EXPECT_EQ(msgs[0].addr, 0x70);
  EXPECT_EQ(msgs[0].flags, 0);
  EXPECT_EQ(msgs[0].len, 1);
  EXPECT_EQ(msgs[0].buf, send.data());
  EXPECT_EQ(msgs[1].addr, 0x70);
  EXPECT_EQ(msgs[1].flags, I2C_M_RD);
  EXPECT_EQ(msgs[1].len, 2);
  EXPECT_EQ(msgs[1].buf, recv.data());
}

TEST(LinuxI2c, WriteOnlyAndReadOnlyBuildOneMessage) {
  const std::array<std::uint8_t, 2> send{0x00, 0x51};
  std::array<i2c_msg, 2> msgs{};
  ASSERT_EQ(build_rdwr(0x71, send, {}, msgs), 1U);
  EXPECT_EQ(msgs[0].flags, 0);
  EXPECT_EQ(msgs[0].len, 2);
  std::array<std::uint8_t, 3> recv{};
  ASSERT_EQ(build_rdwr(0x60, {}, recv, msgs), 1U);
  EXPECT_EQ(msgs[0].flags, I2C_M_RD);
  EXPECT_EQ(msgs[0].len, 3);
}

TEST(LinuxI2c, MissingBusAndNonAdapterAreClearErrors) {
  auto missing = LinuxI2cBus::open("/dev/i2c-obms-missing");
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, "no_device");
  EXPECT_NE(missing.error().message.find("/dev/i2c-obms-missing"), std::string::npos);
  auto not_i2c = LinuxI2cBus::open("/dev/null");
  ASSERT_FALSE(not_i2c);
  EXPECT_EQ(not_i2c.error().code, "not_i2c");
}

TEST(Srf08, RangesInCentimetresAfterTheRangingTime) {
  SimBus bus;
  auto chip = std::make_shared<SimSrf08>();
  bus.attach(0x70, chip);
  chip->set_range_m(1.234);
  Srf08 srf(bus);
  auto rev = srf.software_revision();
  ASSERT_TRUE(rev);
  EXPECT_EQ(*rev, SimSrf08::kSoftwareRevision);
  bus.set_time(1000ms);
  ASSERT_TRUE(srf.start_ranging_cm());
  bus.set_time(1030ms);
  auto busy = srf.read_range_cm();
  ASSERT_TRUE(busy);
  EXPECT_FALSE(busy->has_value());  // the chip NACKs while ranging
  std::array<std::uint8_t, 1> raw{};
  ASSERT_TRUE(bus.transfer(0x70, {}, raw));
  EXPECT_EQ(raw[0], srf08::kBusy);  // a bare read sees the bus pulled high
  bus.set_time(1065ms);
  auto done = srf.read_range_cm();
  ASSERT_TRUE(done);
  ASSERT_TRUE(done->has_value());
  EXPECT_EQ(**done, 123);  // 1.234 m = 123.4 cm, rounded
}

TEST(Srf08, GainAndRangeRegistersLimitTheEcho) {
  SimBus bus;
  auto chip = std::make_shared<SimSrf08>();
  bus.attach(0x70, chip);
  Srf08 srf(bus);
  ASSERT_TRUE(srf.set_gain_and_range(20, 2.0));
  EXPECT_EQ(chip->gain_reg(), 20);
  // (46 * 43 + 43) mm = 2.021 m is the smallest setting covering 2 m.
  EXPECT_EQ(chip->range_reg(), 46);
  EXPECT_NEAR(srf08::max_range_m(46), 2.021, 1e-9);
  chip->set_range_m(2.5);  // beyond the range register: no echo
  ASSERT_TRUE(srf.start_ranging_cm());
  bus.set_time(100ms);
  auto r = srf.read_range_cm();
  ASSERT_TRUE(r && r->has_value());
  EXPECT_EQ(**r, 0);
  EXPECT_FALSE(srf.set_gain_and_range(32, 1.0));
}

TEST(Srf08, MissingChipIsANack) {
  SimBus bus;
  Srf08 srf(bus, 0x71);
  auto r = srf.software_revision();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "nack");
  EXPECT_NE(r.error().message.find("0x71"), std::string::npos);
}

TEST(Cmps, BearingIsTenthsOfADegreeHighByteFirst) {
  SimBus bus;
  auto chip = std::make_shared<SimCmps>();
  bus.attach(0x60, chip);
  chip->set_bearing_deg(271.35);
  Cmps cmps(bus);
  auto v = cmps.software_version();
  ASSERT_TRUE(v);
  EXPECT_EQ(*v, SimCmps::kSoftwareVersion);
  auto b = cmps.bearing_deg();
  ASSERT_TRUE(b);
  EXPECT_NEAR(*b, 271.4, 1e-9);
  std::array<std::uint8_t, 3> regs{};
  ASSERT_TRUE(read_registers(bus, 0x60, cmps::kBearing8Reg, regs));
  EXPECT_EQ(regs[0], 2714 * 256 / 3600);  // 8-bit bearing
  EXPECT_EQ((regs[1] << 8) | regs[2], 2714);
}

TEST(Cmps, HeadingConversionIsCounterClockwiseFromWorldX) {
  // +x points north: a bearing of 90 (east) is a heading of -90.
  EXPECT_NEAR(heading_from_bearing(90.0, 0.0), -90.0, 1e-9);
  EXPECT_NEAR(heading_from_bearing(270.0, 0.0), 90.0, 1e-9);
  EXPECT_NEAR(heading_from_bearing(0.0, 0.0), 0.0, 1e-9);
  EXPECT_NEAR(heading_from_bearing(180.0, 0.0), 180.0, 1e-9);
  for (double h = -179.0; h <= 180.0; h += 13.0) {
    EXPECT_NEAR(heading_from_bearing(bearing_from_heading(h, 30.0), 30.0), h, 1e-9);
  }
}

TEST(I2cPoller, ProbesRangesAndReadsOnExplicitTime) {
  SimBus bus;
  auto ranger = std::make_shared<SimSrf08>();
  auto compass = std::make_shared<SimCmps>();
  bus.attach(0x71, ranger);
  bus.attach(0x60, compass);
  ranger->set_range_m(0.8);
  compass->set_bearing_deg(350.0);
  hal::boards::I2cDeviceConfig srf;
  srf.type = hal::boards::I2cDeviceConfig::Type::srf08;
  srf.address = 0x71;
  hal::boards::I2cDeviceConfig cmp;
  cmp.type = hal::boards::I2cDeviceConfig::Type::cmps;
  cmp.address = 0x60;
  cmp.target.kind = hal::boards::I2cTarget::Kind::compass;
  hal::boards::I2cPoller poller(bus, {srf, cmp});
  ASSERT_TRUE(poller.probe());
  EXPECT_EQ(ranger->range_reg(), srf08::range_reg_for(3.0));
  bus.set_time(0ms);
  EXPECT_FALSE(poller.step(0ms));   // rangings started
  bus.set_time(69ms);
  EXPECT_FALSE(poller.step(69ms));  // not yet
  bus.set_time(70ms);
  ASSERT_TRUE(poller.step(70ms));
  EXPECT_NEAR(poller.values()[0], 0.80, 1e-9);
  EXPECT_NEAR(poller.values()[1], 10.0, 1e-9);  // bearing 350 = 10 deg CCW of north
  EXPECT_EQ(poller.errors(), 0U);
}

TEST(I2cPoller, MissingDeviceFailsTheProbeNamingIt) {
  SimBus bus("/dev/i2c-sim");
  hal::boards::I2cDeviceConfig srf;
  srf.address = 0x72;
  hal::boards::I2cPoller poller(bus, {srf});
  auto r = poller.probe();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, "no_device");
  EXPECT_NE(r.error().message.find("0x72 on /dev/i2c-sim"), std::string::npos);
}

TEST(I2cPoller, ChipsFedBySimulationReadWhatTheSimulatorSees) {
  auto world = sim::load_world(std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json");
  ASSERT_TRUE(world) << world.error().message;
  const sim::Pose start = world->starts[0];
  sim::SimOptions options;
  options.noise_scale = 0.0;
  auto s = sim::Simulation::create(std::move(world.value()), sim::BodySpec{}, options, 7);
  ASSERT_TRUE(s) << s.error().message;
  ASSERT_TRUE(s->place(start));

  SimBus bus;
  auto ranger = std::make_shared<SimSrf08>();
  auto compass = std::make_shared<SimCmps>();
  bus.attach(0x70, ranger);
  bus.attach(0x60, compass);
  hal::boards::I2cDeviceConfig srf;
  hal::boards::I2cDeviceConfig cmp;
  cmp.type = hal::boards::I2cDeviceConfig::Type::cmps;
  cmp.address = 0x60;
  hal::boards::I2cPoller poller(bus, {srf, cmp});
  ASSERT_TRUE(poller.probe());

  s->set_motor_power(true);
  s->set_wheel_setpoints(1.5, 2.0);  // right wheel faster: a gentle left curve
  int cycles = 0;
  for (common::Duration t = 0ms; t <= 1000ms; t += 5ms) {
    s->advance_to(t);
    const auto& sensed = s->sensors();
    bus.set_time(t);
    bus.feed(ranger, [&](SimSrf08& c) { c.set_range_m(sensed.sonar_range_m[0]); });
    bus.feed(compass, [&](SimCmps& c) { c.set_bearing_deg(bearing_from_heading(sensed.compass_heading_deg, 0.0)); });
    if (poller.step(t)) {
      ++cycles;
      // The SRF08 result is the echo at the ping 70 ms earlier, in whole cm.
      EXPECT_GE(poller.values()[0], 0.03);
      EXPECT_LE(poller.values()[0], 3.0);
      EXPECT_NEAR(poller.values()[1], sensed.compass_heading_deg, 0.051);
    }
  }
  EXPECT_EQ(cycles, 10);
  // The robot started facing +y (90 deg) and turned left.
  EXPECT_GT(poller.values()[1], 90.0);
}

// Issue 30: the INA226 battery monitor on the simulated bus.
TEST(Ina226, ReadsBusVoltageAndCurrentThroughTheShunt) {
  SimBus bus;
  auto chip = std::make_shared<SimIna226>(0.002);
  bus.attach(0x40, chip);
  chip->set(26.4, 1.5);
  Ina226 ina(bus, 0.002);
  ASSERT_TRUE(ina.identify());
  auto r = ina.read();
  ASSERT_TRUE(r);
  // 26.4 V / 1.25 mV = 21120 LSB exactly; 1.5 A x 2 mOhm = 3 mV = 1200 x 2.5 uV.
  EXPECT_NEAR(r->bus_voltage_v, 26.4, 1e-9);
  EXPECT_NEAR(r->current_a, 1.5, 1e-9);
  chip->set(25.0, -0.8);  // charging: the shunt voltage is negative
  EXPECT_NEAR(ina.read()->current_a, -0.8, 1e-9);
}

TEST(Ina226, AnotherChipAtTheAddressIsNamed) {
  SimBus bus;
  bus.attach(0x40, std::make_shared<SimCmps>());  // answers, but not with the INA226's IDs
  auto id = Ina226(bus, 0.002).identify();
  ASSERT_FALSE(id);
  EXPECT_EQ(id.error().code, "wrong_device");
  EXPECT_NE(id.error().message.find("0x40 on sim-i2c"), std::string::npos) << id.error().message;
}

TEST(I2cPoller, BatteryMonitorCountsChargeFromTheRestingVoltage) {
  SimBus bus;
  auto chip = std::make_shared<SimIna226>(0.002);
  bus.attach(0x40, chip);
  chip->set(8 * 3.30, 0.0);  // a rested 8S LiFePO4 pack at 3.30 V per cell: 50 % charged
  hal::boards::I2cDeviceConfig d;
  d.type = hal::boards::I2cDeviceConfig::Type::ina226;
  d.address = 0x40;
  d.capacity_ah = 2.0;
  hal::boards::I2cPoller poller(bus, {d});
  ASSERT_TRUE(poller.probe());
  // Read in the poller's cycle: start at 0, read 70 ms later, every 100 ms.
  EXPECT_FALSE(poller.step(0ms));
  ASSERT_TRUE(poller.step(70ms));
  ASSERT_TRUE(poller.battery());
  EXPECT_NEAR(poller.battery()->charge_fraction, 0.5, 1e-9);
  // 7.2 A for ten cycles of 100 ms: 7.2 A s = 1/1000 of 2 A h.
  chip->set(26.0, 7.2);
  int reads = 0;
  for (int ms = 80; ms <= 1070; ms += 10) reads += poller.step(std::chrono::milliseconds(ms)) ? 1 : 0;
  EXPECT_EQ(reads, 10);
  const auto& b = *poller.battery();
  EXPECT_TRUE(b.present);
  EXPECT_NEAR(b.voltage_v, 26.0, 1e-9);
  EXPECT_NEAR(b.current_a, 7.2, 1e-9);
  EXPECT_NEAR(b.charge_fraction, 0.5 - 0.001, 1e-9);
  // The chip stops answering: the battery reads NaN (a fault), never 0.
  SimBus empty;
  hal::boards::I2cPoller gone(empty, {d});
  gone.step(0ms);
  gone.step(70ms);
  ASSERT_TRUE(gone.battery());
  EXPECT_TRUE(std::isnan(gone.battery()->voltage_v));
  EXPECT_EQ(gone.errors(), 1U);
}

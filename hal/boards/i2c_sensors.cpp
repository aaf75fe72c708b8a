#include "hal/boards/i2c_sensors.hpp"

#include <cmath>
#include <limits>

#include "sim/battery.hpp"

namespace hal::boards {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
common::Duration steady_now() noexcept {
  return std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now().time_since_epoch());
}
}  // namespace

I2cPoller::I2cPoller(i2c::Bus& bus, std::vector<I2cDeviceConfig> devices)
    : bus_(bus), devices_(std::move(devices)), values_(devices_.size(), kNaN) {}

common::Result<void> I2cPoller::probe() {
  for (const auto& d : devices_) {
    if (d.type == I2cDeviceConfig::Type::srf08) {
      i2c::Srf08 srf(bus_, d.address);
      auto rev = srf.software_revision();
      if (!rev) return common::fail("no_device", "SRF08 at " + i2c::describe(bus_, d.address) + " missing: " + rev.error().message);
      if (auto r = srf.set_gain_and_range(d.gain, d.max_range_m); !r) return r;
    } else if (d.type == I2cDeviceConfig::Type::ina226) {
      if (auto id = i2c::Ina226(bus_, d.shunt_ohm, d.address).identify(); !id) {
        return common::fail("no_device", "INA226 at " + i2c::describe(bus_, d.address) + " missing: " + id.error().message);
      }
    } else {
      i2c::Cmps cmps(bus_, d.address);
      auto v = cmps.software_version();
      if (!v) return common::fail("no_device", "compass at " + i2c::describe(bus_, d.address) + " missing: " + v.error().message);
    }
  }
  return {};
}

bool I2cPoller::step(common::Duration now) {
  if (!ranging_) {
    if (now < next_start_) return false;
    cycle_start_ = now;
    next_start_ = now + kPeriod;
    for (const auto& d : devices_) {
      if (d.type != I2cDeviceConfig::Type::srf08) continue;
      if (!i2c::Srf08(bus_, d.address).start_ranging_cm()) ++errors_;
    }
    ranging_ = true;
    return false;
  }
  if (now - cycle_start_ < kRangingWait) return false;
  for (std::size_t i = 0; i < devices_.size(); ++i) {
    const auto& d = devices_[i];
    if (d.type == I2cDeviceConfig::Type::srf08) {
      auto r = i2c::Srf08(bus_, d.address).read_range_cm();
      if (!r || !r->has_value()) {
        ++errors_;  // still ranging after 70 ms or no answer: this cycle has no value
        values_[i] = kNaN;
        continue;
      }
      const double m = **r == 0 ? d.max_range_m : **r / 100.0;  // 0 = no echo
      values_[i] = std::fmin(d.max_range_m, std::fmax(d.min_range_m, m));
    } else if (d.type == I2cDeviceConfig::Type::ina226) {
      read_power(d, now);
      values_[i] = battery_ && std::isfinite(battery_->voltage_v) ? battery_->voltage_v : kNaN;
      if (std::isnan(values_[i])) ++errors_;
    } else {
      auto b = i2c::Cmps(bus_, d.address).bearing_deg();
      if (!b) {
        ++errors_;
        values_[i] = kNaN;
        continue;
      }
      values_[i] = i2c::heading_from_bearing(*b, d.x_axis_bearing_deg);
    }
  }
  ranging_ = false;
  return true;
}

void I2cPoller::read_power(const I2cDeviceConfig& d, common::Duration now) {
  BatteryState b;
  b.present = true;
  auto r = i2c::Ina226(bus_, d.shunt_ohm, d.address).read();
  if (!r) {
    b.voltage_v = b.current_a = b.charge_fraction = kNaN;  // a fault, never a zero
    battery_ = b;
    return;
  }
  const double capacity_as = d.capacity_ah * 3600.0;
  if (!have_power_) {
    // The first reading: the pack has rested (nothing ran yet), so its
    // voltage gives the charge on the LiFePO4 curve; counted from then on.
    const double cell_v = r->bus_voltage_v / std::max<std::uint32_t>(1, d.cells_in_series);
    charge_as_ = sim::lifepo4_charge_from_ocv(cell_v) * capacity_as;
    have_power_ = true;
  } else {
    charge_as_ -= r->current_a * common::to_seconds(now - last_power_t_);
    charge_as_ = std::fmin(capacity_as, std::fmax(0.0, charge_as_));
  }
  last_power_t_ = now;
  b.voltage_v = r->bus_voltage_v;
  b.current_a = r->current_a;
  b.charge_fraction = capacity_as > 0.0 ? charge_as_ / capacity_as : kNaN;
  battery_ = b;
}

I2cSensors::I2cSensors(std::string name, std::unique_ptr<i2c::Bus> owned_bus, i2c::Bus* borrowed_bus,
                       std::vector<I2cDeviceConfig> devices, common::Duration silence_timeout)
    : name_(std::move(name)),
      owned_bus_(std::move(owned_bus)),
      bus_(owned_bus_ ? owned_bus_.get() : borrowed_bus),
      poller_(*bus_, std::move(devices)),
      silence_timeout_(silence_timeout),
      snapshot_(poller_.devices().size(), kNaN) {}

common::Result<void> I2cSensors::configure() {
  if (auto r = poller_.probe(); !r) return r;
  stop_.store(false);
  health_.restart(steady_now());  // the first cycle's grace is snapshot_t_ below
  {
    std::lock_guard lock(mutex_);
    snapshot_t_ = steady_now();  // the first cycle has silence_timeout to deliver
    have_all_ = false;
  }
  thread_ = std::thread([this] { run(); });
  return {};
}

void I2cSensors::shutdown() noexcept {
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
}

void I2cSensors::run() noexcept {
  while (!stop_.load()) {
    if (poller_.step(steady_now())) {
      std::lock_guard lock(mutex_);
      bool all = true;
      for (std::size_t i = 0; i < snapshot_.size(); ++i) {
        if (std::isnan(poller_.values()[i])) {
          all = false;
        } else {
          snapshot_[i] = poller_.values()[i];
        }
      }
      // A cycle where a device failed does not refresh the snapshot time, so
      // a device that keeps failing shows as a fault after silence_timeout.
      battery_snapshot_ = poller_.battery();
      if (all) {
        snapshot_t_ = steady_now();
        have_all_ = true;
      }
      errors_.store(poller_.errors());
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

Status I2cSensors::read(common::Duration /*now*/, SensorFrame& out) noexcept {
  bool fresh = false;
  {
    std::lock_guard lock(mutex_);
    fresh = steady_now() - snapshot_t_ <= silence_timeout_;
    const auto& devices = poller_.devices();
    for (std::size_t i = 0; i < devices.size(); ++i) {
      const double v = snapshot_[i];
      if (std::isnan(v)) {
        // Before the first complete cycle the grace period decides alone.
        if (have_all_) fresh = false;
        continue;
      }
      const auto& t = devices[i].target;
      if (t.kind == I2cTarget::Kind::compass) {
        out.compass_heading_deg = v;
      } else if (t.kind == I2cTarget::Kind::sonar && t.index < kMaxSonars) {
        out.sonar_range_m[t.index] = v;
      } else if (t.kind == I2cTarget::Kind::extra && t.index < kMaxExtraSensors) {
        out.extra[t.index] = v;
      }
    }
    if (battery_snapshot_) out.battery = *battery_snapshot_;
  }
  health_.record(fresh, fresh, errors_.load());
  return fresh ? Status::ok : Status::error;
}

}  // namespace hal::boards

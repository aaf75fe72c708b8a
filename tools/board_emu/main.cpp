// board-emu: the MCM and SCM firmware on ptys, on the simulated world.
//
//   board-emu --world etc/worlds/corridor.json --link /tmp/robot
//     prints "mcm /dev/pts/N", "scm /dev/pts/M", "ready", and keeps the
//     symlinks /tmp/robot.mcm and /tmp/robot.scm pointing at the slaves.
//
// Faults (hal/serial/PROTOCOL.md is what a board must do; these break it):
//   --bit-error-rate P   flip each bit on the line with probability P (both ways)
//   --delay-ms N         add N ms latency each way
//   --silence-after S --silence-for D   the line goes dead from S for D seconds
//   --unplug-after S --unplug-for D     close the ptys at S, re-create them
//                                       (same --link paths) D seconds later
// Events go to stdout, one line each: "event <what> t=<seconds>".

// g++ 12 reports a false "potential null pointer dereference" inside CLI11
// 2.1's string splitting; the pragma must precede every include.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <iostream>
#include <thread>

#include "common/version.hpp"
#include "hal/serial/serial_port.hpp"
#include "sim/simulation.hpp"
#include "tools/board_emu/emulator.hpp"

namespace {

std::atomic<bool> g_stop{false};
void on_signal(int /*sig*/) { g_stop.store(true); }

/// The simulator as the boards' physics.
class SimPlant final : public board_emu::Plant {
 public:
  explicit SimPlant(sim::Simulation& s) : sim_(s) {}
  void step(common::Duration dt, const std::array<double, 2>& setpoint) override {
    sim_.set_wheel_setpoints(setpoint[0], setpoint[1]);
    sim_.advance_to(sim_.time() + dt);
  }
  [[nodiscard]] std::array<double, 2> wheel_speed_rad_s() const override { return sim_.sensors().wheel_speed_rad_s; }
  [[nodiscard]] std::array<std::int64_t, 2> encoder_ticks() const override { return sim_.sensors().encoder_ticks; }
  [[nodiscard]] board_emu::ScmInputs sensors() const override {
    const auto& s = sim_.sensors();
    board_emu::ScmInputs in;
    in.sonar_count = std::min(s.sonar_count, in.sonar_range_m.size());
    for (std::size_t i = 0; i < in.sonar_count; ++i) in.sonar_range_m[i] = s.sonar_range_m[i];
    in.sonar_max_range_m = sim_.body().sonars.empty() ? 3.0 : sim_.body().sonars.front().max_range_m;
    in.compass_heading_deg = s.compass_heading_deg;
    in.caster_angle_deg = s.caster_angle_deg;
    in.bumper_bits = s.bumper_bits;
    // The battery monitor: the simulator's pack, discharged by the base load
    // and the motors' load as the MCM drives them.
    in.power.present = s.battery_present;
    if (s.battery_present) {
      in.power.voltage_v = s.battery.voltage_v;
      in.power.current_a = s.battery.current_a;
      in.power.charge_fraction = s.battery.charge_fraction;
      in.power.temperature_c = s.battery.temperature_c;
    }
    return in;
  }
  /// Motor power follows the MCM's enable and the SCM's relay.
  void set_power(bool on) {
    if (!on && sim_.sensors().motor_power) sim_.set_motor_power(false);
    if (on && !sim_.sensors().motor_power) {
      if (sim_.sensors().estop) sim_.reset_emergency_stop();
      sim_.set_motor_power(true);
    }
  }

 private:
  sim::Simulation& sim_;
};

/// One pty: the master the emulator speaks on, a slave it keeps open so the
/// master never sees a hang-up between host sessions, and the symlink.
struct Pty {
  hal::serial::Fd master;
  hal::serial::Fd slave_keeper;
  std::string slave_path;
};

common::Result<Pty> make_pty(const std::string& link) {
  Pty p;
  p.master = hal::serial::Fd(::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC));
  if (!p.master.valid() || ::grantpt(p.master.get()) != 0 || ::unlockpt(p.master.get()) != 0) {
    return common::fail("io", std::string("posix_openpt failed: ") + std::strerror(errno));
  }
  const char* name = ::ptsname(p.master.get());
  if (name == nullptr) return common::fail("io", "ptsname failed");
  p.slave_path = name;
  p.slave_keeper = hal::serial::Fd(::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC | O_NONBLOCK));
  if (!p.slave_keeper.valid()) return common::fail("io", "cannot open " + p.slave_path);
  if (auto r = hal::serial::make_raw(p.slave_keeper.get(), 115200, p.slave_path); !r) return std::move(r).error();
  ::fcntl(p.master.get(), F_SETFL, ::fcntl(p.master.get(), F_GETFL) | O_NONBLOCK);
  if (!link.empty()) {
    // Replace the link atomically so a host re-opening it never sees it missing half-way.
    const std::string tmp = link + ".tmp";
    ::unlink(tmp.c_str());
    if (::symlink(p.slave_path.c_str(), tmp.c_str()) != 0 || ::rename(tmp.c_str(), link.c_str()) != 0) {
      return common::fail("io", "cannot create symlink " + link + ": " + std::strerror(errno));
    }
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Board emulator: MCM and SCM firmware on ptys, physics from the simulator"};
  app.set_version_flag("--version", common::version_line("board-emu"));
  std::string world_path = std::string(OBMS_SOURCE_DIR) + "/etc/worlds/corridor.json";
  std::string link;
  std::string boards = "mcm,scm";
  std::size_t start_index = 0;
  std::uint64_t seed = 1;
  double noise_scale = 1.0;
  double duration_s = 0.0;
  int mcm_version = hal::serial::kProtocolVersion;
  int scm_version = hal::serial::kProtocolVersion;
  double unplug_after_s = -1.0;
  double unplug_for_s = 1.0;
  double battery_charge = 1.0;
  bool no_battery = false;
  board_emu::FaultOptions faults;
  app.add_option("--world", world_path, "world file (etc/worlds/*.json)");
  app.add_option("--start", start_index, "index into the world's starts");
  app.add_option("--seed", seed, "noise seed (also seeds the fault injector)");
  app.add_option("--noise-scale", noise_scale, "sensor noise scale, 0 = exact")->check(CLI::Range(0.0, 10.0));
  app.add_option("--link", link, "symlink prefix: creates PREFIX.mcm and PREFIX.scm");
  app.add_option("--boards", boards, "boards to emulate: mcm,scm | mcm | scm");
  app.add_option("--duration", duration_s, "exit after this many seconds (0 = until SIGINT/SIGTERM)");
  app.add_option("--mcm-protocol-version", mcm_version, "version the MCM claims in HELLO_REPLY")->check(CLI::Range(0, 255));
  app.add_option("--scm-protocol-version", scm_version, "version the SCM claims in HELLO_REPLY")->check(CLI::Range(0, 255));
  app.add_option("--bit-error-rate", faults.bit_error_rate, "probability of flipping each bit")->check(CLI::Range(0.0, 1.0));
  app.add_option("--delay-ms", faults.delay_ms, "added latency each way [ms]")->check(CLI::Range(0, 10000));
  app.add_option("--silence-after", faults.silence_after_s, "line goes dead at this time [s]");
  app.add_option("--silence-for", faults.silence_for_s, "... for this long [s]")->check(CLI::Range(0.0, 1e6));
  app.add_option("--unplug-after", unplug_after_s, "close the ptys at this time [s]");
  app.add_option("--battery-charge", battery_charge, "the pack's charge at start, 0..1")->check(CLI::Range(0.0, 1.0));
  app.add_flag("--no-battery-monitor", no_battery, "the SCM has no battery monitor (sends no POWER_STATUS)");
  app.add_option("--unplug-for", unplug_for_s, "re-create them this much later [s]")->check(CLI::Range(0.0, 1e6));
  CLI11_PARSE(app, argc, argv);
  faults.seed = seed;

  const bool want_mcm = boards.find("mcm") != std::string::npos;
  const bool want_scm = boards.find("scm") != std::string::npos;
  if (!want_mcm && !want_scm) {
    std::cerr << "board-emu: --boards must name mcm and/or scm, got '" << boards << "'\n";
    return 2;
  }
  auto world = sim::load_world(world_path);
  if (!world) {
    std::cerr << "board-emu: " << world.error().message << "\n";
    return 2;
  }
  if (start_index >= world->starts.size()) {
    std::cerr << "board-emu: --start " << start_index << " but " << world_path << " has " << world->starts.size()
              << " starts\n";
    return 2;
  }
  const sim::Pose start = world->starts[start_index];
  sim::SimOptions options;
  options.noise_scale = noise_scale;
  options.battery.enabled = !no_battery;
  options.battery.initial_charge_fraction = battery_charge;
  auto simulation = sim::Simulation::create(std::move(world.value()), sim::BodySpec{}, options, seed);
  if (!simulation) {
    std::cerr << "board-emu: " << simulation.error().message << "\n";
    return 2;
  }
  if (auto placed = simulation->place(start); !placed) {
    std::cerr << "board-emu: " << placed.error().message << "\n";
    return 2;
  }
  SimPlant plant(simulation.value());
  board_emu::BoardEmulator emu(plant, faults, static_cast<std::uint8_t>(mcm_version),
                               static_cast<std::uint8_t>(scm_version));

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  std::signal(SIGPIPE, SIG_IGN);

  const std::string mcm_link = link.empty() ? "" : link + ".mcm";
  const std::string scm_link = link.empty() ? "" : link + ".scm";
  std::array<Pty, 2> ptys;
  auto plug = [&]() -> bool {
    for (int b = 0; b < 2; ++b) {
      const bool want = b == 0 ? want_mcm : want_scm;
      if (!want) continue;
      auto p = make_pty(b == 0 ? mcm_link : scm_link);
      if (!p) {
        std::cerr << "board-emu: " << p.error().message << "\n";
        return false;
      }
      ptys[static_cast<std::size_t>(b)] = std::move(p.value());
      auto& pty = ptys[static_cast<std::size_t>(b)];
      emu.attach(b == 0 ? hal::serial::BoardKind::mcm : hal::serial::BoardKind::scm,
                 hal::serial::Fd(::dup(pty.master.get())));
      std::cout << (b == 0 ? "mcm " : "scm ") << pty.slave_path << "\n";
    }
    std::cout << "ready" << std::endl;
    return true;
  };
  auto unplug = [&] {
    emu.detach(hal::serial::BoardKind::mcm);
    emu.detach(hal::serial::BoardKind::scm);
    for (auto& p : ptys) p = Pty{};
    if (!mcm_link.empty()) ::unlink(mcm_link.c_str());
    if (!scm_link.empty()) ::unlink(scm_link.c_str());
  };
  if (!plug()) return 1;

  const auto t0 = std::chrono::steady_clock::now();
  bool unplugged = false;
  bool replugged = false;
  while (!g_stop.load()) {
    const auto now = std::chrono::duration_cast<common::Duration>(std::chrono::steady_clock::now() - t0);
    const double t = common::to_seconds(now);
    if (duration_s > 0.0 && t >= duration_s) break;
    if (unplug_after_s >= 0.0 && !unplugged && t >= unplug_after_s) {
      unplug();
      unplugged = true;
      std::cout << "event unplug t=" << t << std::endl;
    }
    if (unplugged && !replugged && t >= unplug_after_s + unplug_for_s) {
      replugged = true;
      std::cout << "event replug t=" << t << std::endl;
      if (!plug()) return 1;
    }
    plant.set_power(emu.mcm().enabled() && !emu.scm().estop_latched());
    emu.pump(now);
    for (const auto& e : emu.take_events()) std::cout << "event " << e.what << " t=" << e.t_s << std::endl;
    std::array<pollfd, 2> fds{};
    const auto raw = emu.fds();
    for (std::size_t i = 0; i < 2; ++i) fds[i] = pollfd{raw[i], POLLIN, 0};
    ::poll(fds.data(), fds.size(), 1);
  }
  std::cout << "stats mcm_rx_bad_frames=" << emu.rx_bad_frames(hal::serial::BoardKind::mcm)
            << " scm_rx_bad_frames=" << emu.rx_bad_frames(hal::serial::BoardKind::scm)
            << " setpoints=" << emu.mcm().setpoints_accepted()
            << " max_abs_setpoint_rad_s=" << emu.mcm().max_abs_setpoint_rad_s() << std::endl;
  unplug();
  return 0;
}

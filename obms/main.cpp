// obms: the onboard daemon. `obms --help` lists the flags; etc/obms.toml
// documents every setting. Exceptions stop here.

#include <CLI/CLI.hpp>
#include <spdlog/spdlog.h>

#include <cstdio>
#include <memory>

#include "common/version.hpp"
#include "common/logging.hpp"
#include "learn/kernel.hpp"
#include "obms/backends.hpp"
#include "obms/check_config.hpp"
#include "obms/config.hpp"
#include "obms/daemon.hpp"
#include "store/robot_json.hpp"
#include "store/store.hpp"

namespace {

// --check-config: start-up's checks, nothing opened (obms/check_config.hpp).
int check_config(const obms::Config& config) {
  if (auto r = obms::check_startup(config); !r) {
    spdlog::error("{}", r.error().message);
    return 2;
  }
  const auto warnings = obms::config_warnings(config);
  for (const auto& w : warnings) spdlog::warn("{}: {}", config.source, w);
  std::printf("%s: usable (%zu warning%s)\n", config.source.c_str(), warnings.size(), warnings.size() == 1 ? "" : "s");
  return 0;
}

int run(int argc, char** argv) {
  CLI::App app{"obms: onboard daemon of a teach-by-driving robot (PROTOCOL.md in proto/)"};
  app.set_version_flag("--version", common::version_line("obms"));
  std::string config_file;
  std::string hal;
  std::string world;
  std::string listen;
  std::string db;
  std::string clock;
  std::string log_level;
  std::optional<std::uint64_t> seed;
  std::optional<double> rate;
  std::string model_dir;
  app.add_option("--config", config_file, "settings file (etc/obms.toml documents every key)");
  std::string check_file;
  app.add_option("--check-config", check_file,
                 "load and check FILE (and the other flags) as start-up would, print warnings for settings "
                 "dangerous on a real robot, and exit (0 usable, 2 not) without touching the robot or the database");
  app.add_option("--hal", hal, std::string("backend: ") + obms::known_backends());
  app.add_option("--world", world, "world file for the sim backend");
  std::string mqtt_broker;
  std::string robot_name;
  app.add_option("--mqtt", mqtt_broker, "publish status, telemetry and events to the MQTT broker at HOST:PORT ([mqtt], proto/MQTT.md)");
  app.add_option("--name", robot_name, "the robot's name in MQTT topics ([mqtt] name; default the hostname)");
  std::string foxglove;
  app.add_option("--foxglove", foxglove,
                 "serve the Foxglove WebSocket bridge on HOST:PORT (monitor-only; [foxglove] listen, default "
                 "127.0.0.1:8765; beyond loopback it shows telemetry to anyone who can connect)");
  std::string camera;
  app.add_option("--camera", camera, "capture from this camera backend ([camera] backend: sim, v4l2, none) and enable it")
      ->check(CLI::IsMember({"sim", "v4l2", "none"}));
  app.add_option("--listen", listen, "HOST:PORT to serve on (default 127.0.0.1:7411)");
  app.add_option("--db", db, "SQLite file recording every tick (none: no recording)");
  app.add_option("--clock", clock, "control clock: real or lockstep (sim only)")->check(CLI::IsMember({"real", "lockstep"}));
  app.add_option("--seed", seed, "sim noise seed");
  app.add_option("--rate", rate, "control rate [Hz]");
  app.add_option("--model-dir", model_dir, "directory of model_save/model_load names");
  app.add_option("--log-level", log_level, "trace, debug, info, warn, error, off");
  CLI11_PARSE(app, argc, argv);

  if (!log_level.empty() && !common::is_log_level(log_level)) {
    common::setup_logging("info");
    spdlog::error("--log-level: '{}' is not one of {}", log_level, common::kLogLevelNames);
    return 2;
  }
  common::setup_logging(log_level.empty() ? "info" : log_level);
  const bool check_only = !check_file.empty();
  if (check_only) {
    if (!config_file.empty() && config_file != check_file) {
      spdlog::error("--check-config {} and --config {}: give one file", check_file, config_file);
      return 2;
    }
    config_file = check_file;
  }
  obms::Config config;
  if (!config_file.empty()) {
    auto c = obms::load_config(config_file);
    if (!c) {
      spdlog::error("{}", c.error().message);
      return 2;
    }
    config = std::move(*c);
  }
  if (!log_level.empty()) config.log_level = log_level;
  // Both sources were checked above (the file's by parse_config).
  common::setup_logging(config.log_level);
  if (!hal.empty()) config.hal.backend = hal;
  if (!world.empty()) config.hal.world = world;
  if (!mqtt_broker.empty()) {
    if (auto r = obms::apply_mqtt_broker(config, mqtt_broker); !r) {
      spdlog::error("--mqtt: {}", r.error().message);
      return 2;
    }
  }
  if (!robot_name.empty()) config.mqtt.name = robot_name;
  if (!foxglove.empty()) {
    if (auto r = obms::apply_foxglove_listen(config, foxglove); !r) {
      spdlog::error("--foxglove: {}", r.error().message);
      return 2;
    }
  }
  if (!camera.empty()) {
    config.camera.backend = camera;
    config.camera.enabled = camera != "none";
  }
  if (!db.empty()) config.store.db = db;
  if (!model_dir.empty()) config.model.dir = model_dir;
  if (seed) config.hal.seed = *seed;
  if (rate) config.control.rate_hz = *rate;
  if (clock == "real") config.control.clock = obms::ClockKind::real;
  if (clock == "lockstep") config.control.clock = obms::ClockKind::lockstep;
  if (!listen.empty()) {
    if (auto r = obms::apply_listen(config, listen); !r) {
      spdlog::error("--listen: {}", r.error().message);
      return 2;
    }
  }
  if (auto r = obms::validate(config); !r) {
    spdlog::error("{}", r.error().message);
    return 2;
  }
  // Before the database or the robot is touched (Daemon::start checks it
  // again for in-process users).
  if (obms::listen_verdict(config) == obms::ListenVerdict::refuse) {
    spdlog::error("{}", obms::listen_refusal(config));
    return 2;
  }

  if (check_only) return check_config(config);

  // Process-wide, before the learner's first step ([learning] kernel).
  if (config.learning.kernel) {
    const learn::Kernel got = learn::set_kernel(*config.learning.kernel);
    if (got != *config.learning.kernel)
      spdlog::warn("learning.kernel: this CPU has no AVX2/FMA, the {} kernel runs", learn::to_string(got));
  }
  spdlog::info("learning kernel: {}", learn::to_string(learn::kernel()));

  auto backend = obms::make_backend(config);
  if (!backend) {
    spdlog::error("{}", backend.error().message);
    return 2;
  }
  std::unique_ptr<store::Store> db_store;
  if (!config.store.db.empty()) {
    // Before the robot is activated: a database obms cannot use stops it
    // here with one line naming the file and the problem (PROTOCOL.md 11.4).
    store::StoreOptions options;
    options.max_page_count = config.store.max_page_count;
    options.retry_attempts = config.store.retry_attempts;
    options.retry_initial_backoff_ms = config.store.retry_initial_backoff_ms;
    options.retry_max_backoff_ms = config.store.retry_max_backoff_ms;
    options.frame_budget_bytes = static_cast<std::uint64_t>(config.camera.record_budget_mb * 1048576.0);
    auto s = store::Store::open(config.store.db, options);
    if (!s) {
      spdlog::error("cannot use the database: {} ({})", s.error().message, s.error().code);
      return 2;
    }
    db_store = std::move(*s);
    spdlog::info("recording to {}", config.store.db);
  }
  const std::string world_json = nlohmann::json{{"file", config.hal.world},
                                                {"name", backend->world ? *backend->world : ""},
                                                {"seed", config.hal.seed}}
                                     .dump();

  // The modes this daemon knows: add a user mode here (obms/modes/README.md).
  obms::ModeRegistry modes = obms::ModeRegistry::with_builtins();
  obms::Daemon daemon(std::move(config), std::move(*backend), db_store.get(), std::move(modes));
  if (db_store) daemon.attach_store(*db_store, world_json);
  daemon.on_stopped([&] {
    if (!db_store) return;
    if (auto f = db_store->flush(std::chrono::seconds(5)); !f) spdlog::error("store flush: {}", f.error().message);
  });
  if (auto r = daemon.start(); !r) {
    spdlog::error("cannot start: {}", r.error().message);
    return 1;
  }
  daemon.run(/*handle_signals=*/true);
  db_store.reset();  // ends the session, commits the rest
  spdlog::info("obms stopped");
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "obms: fatal: %s\n", e.what());
    return 1;
  }
}

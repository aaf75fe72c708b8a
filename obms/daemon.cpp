// GCC 12 reports a false -Wnull-dereference inside Boost 1.74's Asio
// scheduler (boost/asio/detail/impl/scheduler.ipp) once it is inlined here.
#pragma GCC diagnostic ignored "-Wnull-dereference"

#include "obms/daemon.hpp"

#include <spdlog/fmt/ranges.h>
#include <spdlog/spdlog.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>

#include "hal/camera/sim_camera.hpp"
#include "hal/camera/v4l2_camera.hpp"
#include "obms/camera/camera_pipeline.hpp"
#include "obms/camera/replay_frames.hpp"
#include "obms/modes/replay_mode.hpp"
#include "obms/realtime.hpp"
#include "store/robot_json.hpp"

namespace obms {

std::string listen_refusal(const Config& config) {
  return config.source + ": [auth] control_token is not set while [server] listen is " + config.server.listen_host +
         ", beyond loopback, and [auth] monitor_token is set: anyone who reaches the port could take the operator "
         "lease and drive the robot. Set [auth] control_token (or control_token_file), or listen on 127.0.0.1";
}

bool is_loopback_host(const std::string& h) {
  boost::system::error_code ec;
  const auto a = boost::asio::ip::make_address(h, ec);
  return h == "localhost" || (!ec && a.is_loopback());
}

ListenVerdict listen_verdict(const Config& config) {
  if (!config.auth.control_token.empty() || is_loopback_host(config.server.listen_host)) return ListenVerdict::serve;
  // Beyond loopback without a control token. With no token at all this is
  // the default set-up pointed at the network by mistake: loopback, loudly.
  // A monitor token shows that someone configured authentication and forgot
  // the half that matters: refusing is clearer than serving half of it.
  return config.auth.monitor_token.empty() ? ListenVerdict::loopback_fallback : ListenVerdict::refuse;
}

namespace {

ServerInfo make_info(const Config& c, const Backend& b, const ModeRegistry& modes, const MotionLimiter& limits) {
  ServerInfo info;
  info.hal = b.name;
  info.world = b.world;
  info.world_starts = b.world_starts;
  info.simulated = b.sim != nullptr;
  info.robot = b.robot->description();
  info.max_wheel_speed_rad_s = limits.max_speed_rad_s();
  info.max_wheel_accel_rad_s2 = c.safety.limits_enabled ? c.safety.max_wheel_accel_rad_s2 : 0.0;
  info.modes = modes.state_names();
  info.drive_modes = modes.drive_names();
  return info;
}

}  // namespace

Daemon::Daemon(Config config, Backend backend, store::SampleSink* sink, ModeRegistry modes)
    : config_(std::move(config)),
      backend_(std::move(backend)),
      modes_(std::move(modes)),
      notifier_(config_.control.watchdog_s),
      signals_(io_) {
  if (listen_verdict(config_) == ListenVerdict::loopback_fallback) {
    spdlog::warn("no auth tokens configured: listening on loopback only (127.0.0.1), not on the configured address {}; "
                 "set [auth] control_token (and monitor_token) to serve the network",
                 config_.server.listen_host);
    config_.server.listen_host = "127.0.0.1";
  } else if (config_.auth.control_token.empty() && config_.auth.monitor_token.empty()) {
    spdlog::info("no auth tokens configured: serving loopback only");
  }
  if (config_.control.clock == ClockKind::lockstep) {
    auto c = std::make_unique<common::SimClock>();
    sim_clock_ = c.get();
    clock_ = std::move(c);
  } else {
    clock_ = std::make_unique<common::SteadyClock>();
  }
  // Wall-clock stamps (ROS 2, Foxglove) are this plus the control-clock
  // time, so every watcher gives one tick the same Unix time.
  unix_ns_at_zero_ = std::chrono::duration_cast<std::chrono::nanoseconds>(
                         std::chrono::system_clock::now().time_since_epoch() - clock_->now())
                         .count();
  const auto& desc = backend_.robot->description();
  const MotionLimiter limits(config_.safety.limits_enabled, config_.safety.max_wheel_speed_rad_s,
                             config_.safety.max_wheel_accel_rad_s2, desc.max_wheel_speed_rad_s);
  learner_ = std::make_unique<Learner>(desc, config_.learning, limits.max_speed_rad_s());
  supervisor_ = std::make_unique<Supervisor>(*backend_.robot, backend_.sim, *clock_, board_, config_, modes_, *learner_, sink);
  server_ = std::make_unique<Server>(io_, config_, board_, *clock_, make_info(config_, backend_, modes_, limits));
  board_.set_waker([s = server_.get()] { s->wake(); });
  // The camera has three kinds of consumer: the bridge's viewers (Foxglove,
  // the web monitor), ROS 2 subscribers of its image topic, and, with a
  // database and [camera] record_rate_hz > 0, the open session recording it.
  const bool camera_records = config_.camera.enabled && config_.camera.record_rate_hz > 0.0 && !config_.store.db.empty();
  if (config_.foxglove.enabled || (config_.ros2.enabled && config_.camera.enabled) || camera_records) {
    foxglove::BridgeFacts facts;
    facts.robot = desc;
    facts.unix_ns_at_zero = unix_ns_at_zero_;
    if (backend_.sim != nullptr && !config_.hal.world.empty()) {
      // The scene shows the world's walls; the backend already read this
      // file, so a failure here only costs the walls in the picture.
      auto w = sim::load_world(config_.hal.world, sim::WorldCheck{0.0});
      if (w) facts.world = std::move(*w);
      else spdlog::warn("foxglove bridge: no walls in the scene: {}", w.error().message);
    }
    start_camera(facts);
    if (facts.camera) {
      ros2_camera_ = ros2::CameraFacts{facts.camera->width, facts.camera->height, facts.camera->fx_px,
                                       facts.camera->fy_px,  facts.camera->cx_px,  facts.camera->cy_px};
    }
    if (config_.foxglove.enabled) {
      // On the watchers' own io_context and thread: no watcher can take the
      // TCP clients' time (issue 27).
      bridge_ = std::make_unique<FoxgloveBridge>(watchers_io_, config_.foxglove, std::move(facts), config_.control.rate_hz);
      if (camera_) bridge_->on_camera_demand([this](std::size_t viewers) { set_camera_viewers(false, viewers); });
      // The page's e-stop (proto/FOXGLOVE.md, "The e-stop"): the bridge has no
      // authentication, so only on loopback, where whoever reaches the port
      // is already on this machine; and only when a monitor may stop the
      // robot, since that is what the page is. It is sent as a monitor's
      // estop (not the lease holder's): clearing it still needs the lease.
      const std::string& host = config_.foxglove.listen_host;
      const bool loopback = host.rfind("127.", 0) == 0 || host == "::1" || host == "localhost";
      if (loopback && config_.server.monitor_may_estop) {
        const std::uint64_t id = server_->enable_web_estop();
        bridge_->offer_estop([b = &board_, id] { b->push_request(LoopRequest{id, false, std::nullopt, EstopCmd{}}); });
      }
    }
  }
  if (!bridge_ && !config_.ros2.enabled && !camera_records && config_.camera.enabled) {
    spdlog::warn("camera: [camera] is enabled but nobody could watch it ([foxglove] and [ros2] are off, the web "
                 "monitor is served by the bridge, and nothing records frames): the camera is not started");
  }
  if (config_.mqtt.enabled) {
    proto::Json facts{{"hal", backend_.name}, {"world", backend_.world ? proto::Json(*backend_.world) : proto::Json()}};
    // The sonar geometry, as welcome.robot gives it to TCP clients: without
    // it a broker-fed view cannot say which way each sonar points.
    proto::Json angles = proto::Json::array();
    proto::Json max_m = proto::Json::array();
    for (const auto& sonar : desc.sonars) {
      angles.push_back(sonar.angle_deg);
      max_m.push_back(sonar.max_range_m);
    }
    facts["robot"] = {{"sonar_angles_deg", std::move(angles)}, {"sonar_max_m", std::move(max_m)}};
    mqtt_ = std::make_unique<MqttPublisher>(config_.mqtt, std::move(facts), config_.control.rate_hz);
    server_->set_mqtt(mqtt_.get());
  }
  if (bridge_ || mqtt_ || config_.ros2.enabled) {
    std::vector<WatcherFeed::Sink> sinks;
    if (config_.ros2.enabled) {
      // ros2_ is made in start(), before the watchers' thread runs.
      sinks.push_back({[this](const proto::Telemetry& t) {
                         if (ros2_) ros2_->on_tick(t);
                       },
                       {}});
    }
    if (bridge_) {
      sinks.push_back({[this, b = bridge_.get()](const proto::Telemetry& t) {
                         b->on_tick(t);
                         // A replay shows the recorded frames, paced like its samples.
                         if (!replay_frames_) return;
                         auto frame = replay_frames_->on_tick(t);
                         replaying_ = replay_frames_->active();
                         if (frame) b->on_camera_frame(t.t_s, frame->data);
                       },
                       [b = bridge_.get()](const proto::Json& e) { b->on_event(e); }});
    }
    if (mqtt_) {
      sinks.push_back({[m = mqtt_.get()](const proto::Telemetry& t) { m->on_tick(t); },
                       [m = mqtt_.get()](const proto::Json& e) { m->on_event(e); }});
    }
    feed_ = std::make_unique<WatcherFeed>([this](std::function<void()> f) { boost::asio::post(watchers_io_, std::move(f)); },
                                          std::move(sinks));
    server_->set_watchers(feed_.get());
  }
  supervisor_->on_mode_change([this](std::string_view mode) { notifier_.status("mode: " + std::string(mode)); });
  loop_ = std::make_unique<ControlLoop>(*supervisor_, board_, config_, sim_clock_, [this] { notifier_.heartbeat(); });
  server_->set_loop_status([this, l = loop_.get()] {
    const LoopStatus s = l->status();
    return proto::Json{{"period_ms", 1e3 * s.period_s},
                       {"overruns", s.overruns},
                       {"worst_late_ms", 1e3 * s.worst_late_s},
                       {"realtime", proto::Json{{"priority", s.realtime.priority},
                                                {"memory_locked", s.realtime.memory_locked},
                                                {"cpus", s.realtime.cpus},
                                                {"io_priority", io_priority_.load()}}}};
  });
}

Daemon::~Daemon() {
  loop_->stop();
  if (camera_) camera_->stop();  // no frame is posted to the watchers after this
  stop_watchers();
  camera_.reset();
}

void Daemon::start_camera(foxglove::BridgeFacts& facts) {
  const CameraConfig& cc = config_.camera;
  if (!cc.enabled || cc.backend == "none") return;
  std::unique_ptr<hal::Camera> camera;
  if (cc.backend == "sim") {
    if (backend_.sim == nullptr || !facts.world) {
      spdlog::warn("camera: backend sim needs the simulator and its world ([hal] backend = \"sim\", hal.world); "
                   "running without a camera");
      return;
    }
    sim::CameraOptions options;
    options.width = cc.width;
    options.height = cc.height;
    // The rendered view from the mount's forward offset and height (the sim
    // camera looks level along the body's heading).
    options.mount_forward_m = cc.mount_x_m;
    options.mount_height_m = cc.mount_z_m;
    if (cc.mount_y_m != 0.0 || cc.mount_yaw_deg != 0.0 || cc.mount_pitch_deg != 0.0) {
      spdlog::warn("camera: the sim camera renders from mount_x_m and mount_z_m only, level and straight ahead; "
                   "mount_y_m, mount_yaw_deg and mount_pitch_deg move its frame in /tf, not its picture");
    }
    // The pose comes from the latest published tick, copied under the
    // blackboard's lock: the control thread never waits for the camera.
    camera = std::make_unique<hal::SimCamera>(*facts.world, options, [board = &board_] { return board->latest_truth(); });
  } else {
    // Frames are stamped with the control clock when they are dequeued.
    camera = std::make_unique<hal::V4l2Camera>(hal::V4l2Options{cc.device, cc.width, cc.height, cc.rate_hz},
                                               [clock = clock_.get()] { return clock->now(); });
  }
  // Frames go to the watchers' thread; at most two wait there, the others
  // are dropped: a slow bridge never makes the camera thread wait.
  auto pending = std::make_shared<std::atomic<int>>(0);
  camera_ = std::make_unique<CameraPipeline>(
      std::move(camera), cc.rate_hz, cc.jpeg_quality, [this, pending](std::shared_ptr<const JpegFrame> frame) {
        record_frame(*frame);
        if (!bridge_) return;
        if (pending->load() >= 2) return;
        pending->fetch_add(1);
        boost::asio::post(watchers_io_, [this, pending, frame = std::move(frame)] {
          pending->fetch_sub(1);
          // During a replay the watchers see the recorded frames instead.
          if (bridge_ && !replaying_) bridge_->on_camera_frame(common::to_seconds(frame->capture_t), frame->jpeg);
          // ros2_ is set in start(), before the watchers' thread runs this.
          if (ros2_) ros2_->on_camera_frame(common::to_seconds(frame->capture_t),
                                            std::shared_ptr<const std::string>(frame, &frame->jpeg));
        });
      });
  if (auto r = camera_->start(); !r) {
    spdlog::warn("camera: {}; running without a camera", r.error().message);
    camera_.reset();
    return;
  }
  const hal::CameraIntrinsics k = camera_->intrinsics();
  // The size the camera gives (a V4L2 device may choose another than asked).
  facts.camera = foxglove::CameraFacts{static_cast<std::uint32_t>(std::lround(2.0 * k.cx_px)),
                                       static_cast<std::uint32_t>(std::lround(2.0 * k.cy_px)), k.fx_px, k.fy_px,
                                       k.cx_px, k.cy_px,
                                       foxglove::CameraMount{cc.mount_x_m, cc.mount_y_m, cc.mount_z_m,
                                                             cc.mount_yaw_deg, cc.mount_pitch_deg}};
  spdlog::info("camera: {} at {} Hz, JPEG quality {}, captured only while someone watches (Foxglove /obms/camera, ROS 2 /camera/image_raw/compressed) or a session records",
               camera_->name(), cc.rate_hz, cc.jpeg_quality);
}

void Daemon::set_camera_viewers(bool from_ros2, std::size_t n) {
  std::lock_guard lock(camera_viewers_.mutex);
  (from_ros2 ? camera_viewers_.ros2 : camera_viewers_.bridge) = n;
  if (camera_) camera_->set_viewers(camera_viewers_.bridge + camera_viewers_.ros2);
}

void Daemon::record_frame(const JpegFrame& frame) {
  store::Store* store = frame_store_.load(std::memory_order_acquire);
  const double rate = config_.camera.record_rate_hz;
  if (store == nullptr || rate <= 0.0 || !store->current_session()) return;
  // At record_rate_hz of capture time (a frame a little early counts: the
  // capture period jitters), whatever the rate the viewers get.
  const auto period = common::Duration(static_cast<std::int64_t>(0.95e9 / rate));
  if (any_recorded_ && frame.capture_t - last_recorded_t_ < period) return;
  auto record = std::make_shared<store::FrameRecord>();
  Snapshot snap;
  board_.latest(snap);
  if (snap.tick > 0) record->tick = snap.tick - 1;  // the newest tick published (ticks count from 0)
  record->capture_t = frame.capture_t;
  record->width = frame.width;
  record->height = frame.height;
  if (camera_) {
    const hal::CameraIntrinsics k = camera_->intrinsics();
    record->intrinsics = std::array<double, 4>{k.fx_px, k.fy_px, k.cx_px, k.cy_px};
  }
  record->data = frame.jpeg;
  const store::FrameOffer offered = store->offer_frame(std::move(record));
  if (offered == store::FrameOffer::queued) {
    last_recorded_t_ = frame.capture_t;
    any_recorded_ = true;
  } else if (offered == store::FrameOffer::budget && !budget_announced_) {
    budget_announced_ = true;
    const store::StoreStats st = store->stats();
    proto::CameraRecordingEvent event;
    event.recorded_bytes = st.frame_bytes;
    event.budget_bytes = static_cast<std::uint64_t>(config_.camera.record_budget_mb * 1048576.0);
    spdlog::warn("camera: recording frames stopped: {} bytes of frames reached [camera] record_budget_mb = {} "
                 "(samples and events are still recorded)",
                 event.recorded_bytes, config_.camera.record_budget_mb);
    store->log_event({"camera_recording",
                      frame.capture_t,
                      std::nullopt,
                      proto::to_json(proto::ServerEvent{event}).dump()});
    // Client 0's lines go to every client (as replay_end).
    board_.push_reply(LoopReply{0, std::nullopt, proto::ServerEvent{std::move(event)}});
  }
}

void Daemon::stop_watchers() {
  if (watchers_thread_.joinable()) {
    watchers_work_.reset();
    watchers_io_.stop();
    watchers_thread_.join();
  }
  ros2_.reset();  // after the watchers' thread, which feeds it
}

void Daemon::attach_store(store::Store& store, std::string world_json) {
  frame_store_.store(&store, std::memory_order_release);
  if (camera_ && config_.camera.record_rate_hz > 0.0) {
    // Capture for the recording only while a session is open and the budget lasts.
    camera_->set_recording(config_.camera.record_rate_hz, [s = &store] {
      return s->current_session().has_value() && !s->stats().frame_budget_reached;
    });
  }
  if (bridge_) replay_frames_ = std::make_unique<ReplayFrames>(store.path());
  recording_ = std::make_unique<Recording>(store, board_, config_, store::robot_to_json(backend_.robot->description()),
                                           std::move(world_json));
  // Replay is a mode like the others; it exists only with a database.
  // Its end is an event for every client (the server sends client 0's lines to all).
  auto replay = std::make_unique<ReplayMode>([&board = board_](proto::ServerEvent event) {
    board.push_reply(LoopReply{0, std::nullopt, std::move(event)});
  });
  ReplayMode* replay_mode = replay.get();
  if (!modes_.add(std::move(replay))) replay_mode = nullptr;  // a user mode already took the name
  supervisor_->set_recording(recording_.get(), replay_mode);
  server_->set_modes(modes_);
  server_->set_store_status([r = recording_.get()] { return r->status(); });
}

common::Result<void> Daemon::start() {
  if (listen_verdict(config_) == ListenVerdict::refuse) {
    return common::fail("bad_config", listen_refusal(config_));
  }
  // A mirror that this robot's sensors cannot support is a start-up error,
  // not a silently unmirrored teaching session.
  if (auto m = Learner::mirror_for(backend_.robot->description(), config_.learning); !m) return m.error();
  if (auto c = check_cpu_affinity(config_.control.cpu_affinity, allowed_cpus(), config_.source); !c) return c.error();
  // The ports first: a port in use must fail before the supervisor
  // activates the robot or the recording opens a session (issue 26: an
  // empty session was left in the database). Nothing is accepted until
  // server_->start(); a client meanwhile waits in the listen backlog.
  if (auto r = server_->listen(); !r) return r;
  if (bridge_) {
    if (auto r = bridge_->listen(); !r) return r;
  }
  if (auto r = supervisor_->start(); !r) return r;
  if (mqtt_) {
    // A broker that is down is no reason not to start: it is retried.
    if (auto r = mqtt_->start(); !r) {
      supervisor_->stop();
      return r;
    }
  }
  if (config_.ros2.enabled) {
    ros2::Facts facts;
    facts.robot = backend_.robot->description();
    facts.world_known = backend_.sim != nullptr;
    facts.battery = true;  // /battery_state whenever telemetry has `battery`
    facts.camera = ros2_camera_;
    ros2::PublisherOptions options;
    if (camera_) options.on_camera_demand = [this](std::size_t n) { set_camera_viewers(true, n); };
    options.domain_id = config_.ros2.domain_id;
    options.interfaces = config_.ros2.interfaces;
    if (config_.ros2.cmd_vel) {
      server_->enable_ros2_operator("ros2");
      // On a Fast DDS thread: the twist goes to the io thread, which owns
      // the lease. A twist posted while obms stops is dropped with io_.
      options.on_cmd_vel = [this](const ros2::Twist& t) {
        boost::asio::post(io_, [this, v = t.linear_x, w = t.angular_z] { server_->on_ros2_twist(v, w); });
      };
    }
    auto p = ros2::Publisher::create(std::move(options), std::move(facts), unix_ns_at_zero_);
    if (!p) {
      supervisor_->stop();
      if (mqtt_) mqtt_->stop();
      return std::move(p).error();
    }
    ros2_ = std::move(*p);
    spdlog::warn("ROS 2 topics on DDS domain {} ({}): DDS has no authentication; anyone who reaches {} reads them",
                 config_.ros2.domain_id,
                 config_.ros2.interfaces.empty() ? std::string("every interface") : fmt::format("{}", fmt::join(config_.ros2.interfaces, ", ")),
                 config_.ros2.interfaces.empty() ? std::string("this host's networks") : std::string("those interfaces"));
    if (config_.ros2.cmd_vel) {
      spdlog::warn("ROS 2 /cmd_vel drives the robot (operator 'ros2', under the lease{}): DDS has no authentication; "
                   "anyone who reaches {} on domain {} can drive it",
                   config_.ros2.allow_takeover ? ", which it may take over from a person" : "",
                   config_.ros2.interfaces.empty() ? std::string("this host's networks")
                                                   : fmt::format("{}", fmt::join(config_.ros2.interfaces, ", ")),
                   config_.ros2.domain_id);
    }
  }
  server_->start();
  if (bridge_) bridge_->start();
  if (bridge_ || mqtt_ || ros2_) {
    watchers_work_.emplace(watchers_io_.get_executor());
    watchers_thread_ = std::thread([this] { watchers_io_.run(); });
  }
  loop_->start();
  spdlog::info("obms serving on {}:{} (hal {}, clock {}, {} Hz)", config_.server.listen_host, server_->port(),
               backend_.name, to_string(config_.control.clock), config_.control.rate_hz);
  return {};
}

void Daemon::run(bool handle_signals) {
  if (handle_signals) {
    signals_.add(SIGTERM);
    signals_.add(SIGINT);
    signals_.async_wait([this](const boost::system::error_code& ec, int sig) {
      if (!ec) shutdown_now(sig == SIGTERM ? "SIGTERM" : "SIGINT");
    });
  }
  // The io thread's priority last: every other thread has been started by
  // now, and a thread started from this one would inherit SCHED_FIFO.
  if (config_.control.clock == ClockKind::real) {
    const IoRealtimeState io_rt = apply_io_realtime(config_.control.io_realtime_priority, RealtimeCalls::system());
    if (!io_rt.warning.empty()) spdlog::warn("{}", io_rt.warning);
    if (io_rt.priority > 0) spdlog::info("io thread: SCHED_FIFO priority {}", io_rt.priority);
    io_priority_.store(io_rt.priority);
  }
  notifier_.ready("mode: idle, serving on " + config_.server.listen_host + ":" + std::to_string(server_->port()));
  io_.run();
  stop_watchers();
}

void Daemon::request_shutdown(std::string reason) {
  boost::asio::post(io_, [this, reason = std::move(reason)] { shutdown_now(reason); });
}

void Daemon::shutdown_now(const std::string& reason) {
  if (shutting_down_) return;
  shutting_down_ = true;
  spdlog::info("shutting down ({}): wheels to zero, telling clients", reason);
  notifier_.stopping();
  loop_->stop();  // wheels zeroed and robot deactivated before anyone is told
  if (on_stopped_) on_stopped_();
  boost::system::error_code ec;
  signals_.cancel(ec);
  // The TCP clients are told and flushed, then the bridge's clients get
  // their close on the watchers' thread (the server's last events were
  // posted there before it, so they go first), then the io thread stops;
  // run() joins the watchers' thread.
  server_->shutdown(reason, [this] {
    if (bridge_ && watchers_thread_.joinable()) {
      boost::asio::post(watchers_io_, [this] {
        bridge_->stop([this] { boost::asio::post(io_, [this] { io_.stop(); }); });
      });
    } else {
      io_.stop();
    }
  });
  if (mqtt_) mqtt_->stop();  // status "offline" (shutdown), then disconnect
}

}  // namespace obms

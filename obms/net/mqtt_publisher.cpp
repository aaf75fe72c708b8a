#include "obms/net/mqtt_publisher.hpp"

#include <mosquitto.h>
#include <spdlog/spdlog.h>
#include <unistd.h>

#include <cmath>
#include <cstring>
#include <thread>

namespace obms {

using proto::Json;

namespace {

constexpr std::size_t kMaxInFlight = 64;  // QoS 1 events awaiting PUBACK at once
// A connection up this long was a success: the backoff starts again from
// reconnect_min_s. One dropped sooner counts as a failed attempt.
constexpr auto kHealthyConnection = std::chrono::seconds(10);
// At most one connection-failure line per this interval (after the first).
constexpr auto kFailureLogInterval = std::chrono::seconds(30);

std::string hostname() {
  char buf[256] = {};
  if (::gethostname(buf, sizeof buf - 1) != 0 || buf[0] == '\0') return "obms";
  std::string h(buf);
  for (char& c : h)
    if (c == '/' || c == '+' || c == '#') c = '_';
  return h;
}

struct LibraryInit {
  LibraryInit() { mosquitto_lib_init(); }
  ~LibraryInit() { mosquitto_lib_cleanup(); }
};

std::string broker_text(const MqttConfig& c) { return c.broker_host + ":" + std::to_string(c.broker_port); }

}  // namespace

MqttPublisher::MqttPublisher(const MqttConfig& config, Json facts, double tick_rate_hz)
    : config_(config),
      facts_(std::move(facts)),
      name_(config.name.empty() ? hostname() : config.name),
      telemetry_decimator_(config.telemetry_rate_hz, tick_rate_hz > 0.0 ? 1.0 / tick_rate_hz : 0.0) {
  static LibraryInit init;  // once per process, torn down at exit
}

MqttPublisher::~MqttPublisher() {
  stop();
  if (mosq_ != nullptr) mosquitto_destroy(mosq_);
}

std::string MqttPublisher::topic(const char* leaf) const { return config_.topic_prefix + "/" + name_ + "/" + leaf; }

common::Result<void> MqttPublisher::start() {
  const std::string id = "obms-" + name_ + "-" + std::to_string(::getpid());
  mosq_ = mosquitto_new(id.c_str(), true, this);
  if (mosq_ == nullptr) return common::fail("mqtt", "mqtt: cannot create a client (libmosquitto)");
  mosquitto_int_option(mosq_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311);
  // run() drives the network on its own thread while the io thread publishes.
  mosquitto_threaded_set(mosq_, true);
  // Small messages at 5-20 Hz: Nagle's algorithm would hold them for the
  // peer's delayed ACK (tens of ms).
  mosquitto_int_option(mosq_, MOSQ_OPT_TCP_NODELAY, 1);
  mosquitto_connect_callback_set(mosq_, &MqttPublisher::on_connect_cb);
  mosquitto_disconnect_callback_set(mosq_, &MqttPublisher::on_disconnect_cb);
  mosquitto_publish_callback_set(mosq_, &MqttPublisher::on_publish_cb);
  // The broker says "offline" for us when the link dies without a goodbye.
  const std::string will = Json{{"name", name_}, {"state", "offline"}, {"reason", "lost"}}.dump();
  if (mosquitto_will_set(mosq_, topic("status").c_str(), static_cast<int>(will.size()), will.data(), 1, true) != MOSQ_ERR_SUCCESS)
    return common::fail("mqtt", "mqtt: cannot set the last will");
  if (!config_.username.empty()) {
    if (mosquitto_username_pw_set(mosq_, config_.username.c_str(),
                                  config_.password.empty() ? nullptr : config_.password.c_str()) != MOSQ_ERR_SUCCESS)
      return common::fail("mqtt", "mqtt: cannot set the credentials");
  }
  if (!config_.tls_ca_file.empty()) {
    const int rc = mosquitto_tls_set(mosq_, config_.tls_ca_file.c_str(), nullptr,
                                     config_.tls_cert_file.empty() ? nullptr : config_.tls_cert_file.c_str(),
                                     config_.tls_key_file.empty() ? nullptr : config_.tls_key_file.c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS)
      return common::fail("bad_config", "mqtt.tls_ca_file: cannot use the TLS files: " + std::string(mosquitto_strerror(rc)));
  }
  // run() connects and reconnects itself (not libmosquitto's loop_forever,
  // whose own backoff restarts at every connection that the broker accepts
  // and then drops), so the configured backoff holds whatever the failure.
  started_ = true;
  stopping_ = false;
  thread_ = std::thread([this] { run(); });
  spdlog::info("mqtt: publishing as '{}' to {} under {}/{}/", name_, broker_text(config_), config_.topic_prefix, name_);
  return {};
}

void MqttPublisher::run() {
  double backoff = config_.reconnect_min_s;
  while (!stopping_) {
    {
      std::lock_guard lock(mutex_);
      connack_ = false;
      refused_ = false;
    }
    const int rc = mosquitto_connect(mosq_, config_.broker_host.c_str(), config_.broker_port,
                                     static_cast<int>(std::lround(config_.keepalive_s)));
    std::string why;
    Failure kind = Failure::unreachable;
    if (rc == MOSQ_ERR_SUCCESS) {
      // Until the link fails or stop(); publishes from other threads wake it.
      int end = MOSQ_ERR_SUCCESS;
      while (!stopping_ && end == MOSQ_ERR_SUCCESS) end = mosquitto_loop(mosq_, -1, 1);
      if (stopping_) break;
      if (connected_.exchange(false)) disconnects_.fetch_add(1);
      std::lock_guard lock(mutex_);
      // A connection that stayed up a while was a success: the backoff
      // starts again from its least. One accepted and dropped at once
      // (or answered with garbage) is a failure like any other.
      if (connack_ && std::chrono::steady_clock::now() - connack_at_ >= kHealthyConnection) {
        backoff = config_.reconnect_min_s;
        failures_logged_ = false;  // the loss of a good link is always logged
      }
      kind = connack_ ? Failure::lost : Failure::dropped;
      if (!refused_) last_error_ = std::string(connack_ ? "lost: " : "connect: ") + mosquitto_strerror(end);
      why = last_error_;
    } else {
      why = rc == MOSQ_ERR_ERRNO ? std::string(std::strerror(errno)) : mosquitto_strerror(rc);
      std::lock_guard lock(mutex_);
      last_error_ = "connect: " + why;
    }
    report_failure(why, kind, backoff);
    std::unique_lock lock(mutex_);
    wake_.wait_for(lock, std::chrono::duration<double>(backoff), [this] { return stopping_.load(); });
    backoff = std::min(2.0 * backoff, config_.reconnect_max_s);
  }
}

void MqttPublisher::report_failure(const std::string& why, Failure kind, double delay_s) {
  // A broker that fails every few seconds must not fill the journal: the
  // first failure is logged, then at most one line per kFailureLogInterval
  // with the count of those not logged.
  std::uint64_t unlogged = 0;
  bool refused = false;
  {
    std::lock_guard lock(mutex_);
    refused = refused_;
    const auto now = std::chrono::steady_clock::now();
    if (failures_logged_ && now - last_failure_log_ < kFailureLogInterval) {
      ++failures_unlogged_;
      return;
    }
    failures_logged_ = true;
    last_failure_log_ = now;
    unlogged = failures_unlogged_;
    failures_unlogged_ = 0;
  }
  const auto colon = why.find(": ");
  const std::string detail = colon == std::string::npos ? why : why.substr(colon + 2);
  const std::string more = unlogged > 0 ? " (" + std::to_string(unlogged) + " failures not logged since the last report)" : "";
  if (refused) {
    spdlog::error("mqtt: broker {} refused the connection: {} (check [mqtt] username/password_file); retrying in {:.1f} s{}",
                  broker_text(config_), detail, delay_s, more);
  } else if (kind == Failure::lost) {
    spdlog::warn("mqtt: lost the broker {} ({}), reconnecting in {:.1f} s{}", broker_text(config_), detail, delay_s, more);
  } else if (kind == Failure::dropped) {
    spdlog::warn("mqtt: broker {} closed the connection before accepting it ({}), retrying in {:.1f} s{}",
                 broker_text(config_), detail, delay_s, more);
  } else {
    spdlog::warn("mqtt: broker {} not reachable ({}), retrying in {:.1f} s (backoff {}-{} s){}", broker_text(config_), detail,
                 delay_s, config_.reconnect_min_s, config_.reconnect_max_s, more);
  }
}

void MqttPublisher::stop() {
  if (!started_.exchange(false)) return;
  if (connected_) {
    const std::string bye = Json{{"name", name_}, {"state", "offline"}, {"reason", "shutdown"}}.dump();
    // Counted in flight before it is handed over, so the wait below is for
    // its acknowledgement too: uncounted, the wait could end at once and the
    // disconnect overtake the goodbye still in the library's queue (seen in
    // CI under load: the broker kept "online").
    {
      std::lock_guard lock(mutex_);
      ++in_flight_;
    }
    int mid = 0;
    if (mosquitto_publish(mosq_, &mid, topic("status").c_str(), static_cast<int>(bye.size()), bye.data(), 1, true) !=
        MOSQ_ERR_SUCCESS) {
      std::lock_guard lock(mutex_);
      if (in_flight_ > 0) --in_flight_;
    }
    // The goodbye is worth a moment: otherwise the broker keeps "online".
    for (int i = 0; i < 100 && connected_; ++i) {
      {
        std::lock_guard lock(mutex_);
        if (in_flight_ == 0) break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }
  stopping_ = true;
  mosquitto_disconnect(mosq_);  // ends the network loop
  wake_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void MqttPublisher::on_connect_cb(mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  if (rc != 0) {
    // The broker answered and refused (bad credentials, not authorised...):
    // run() logs it and retries with backoff, obms runs on.
    std::lock_guard lock(p->mutex_);
    p->refused_ = true;
    p->last_error_ = std::string("refused: ") + mosquitto_connack_string(rc);
    return;
  }
  p->connected_ = true;
  p->connects_.fetch_add(1);
  {
    std::lock_guard lock(p->mutex_);
    p->connack_ = true;
    p->connack_at_ = std::chrono::steady_clock::now();
    p->last_error_.clear();
    p->in_flight_ = 0;  // the library resends its own unacknowledged messages
  }
  spdlog::info("mqtt: connected to {}", broker_text(p->config_));
  p->publish_status();
  p->pump_events();
}

void MqttPublisher::on_disconnect_cb(mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  const bool was = p->connected_.exchange(false);
  if (rc == 0) return;  // our own disconnect at stop()
  p->disconnects_.fetch_add(was ? 1 : 0);
  if (was) {  // (after a refusal the refusal's reason is the one to keep); run() logs it
    std::lock_guard lock(p->mutex_);
    p->last_error_ = std::string("lost: ") + mosquitto_strerror(rc);
  }
}

void MqttPublisher::on_publish_cb(mosquitto*, void* self, int) {
  auto* p = static_cast<MqttPublisher*>(self);
  {
    std::lock_guard lock(p->mutex_);
    if (p->in_flight_ > 0) --p->in_flight_;
  }
  p->pump_events();
}

void MqttPublisher::pump_events() {
  std::lock_guard lock(mutex_);
  while (connected_ && !events_.empty() && in_flight_ < kMaxInFlight) {
    const std::string& e = events_.front();
    int mid = 0;
    const int rc = mosquitto_publish(mosq_, &mid, topic("events").c_str(), static_cast<int>(e.size()), e.data(), 1, false);
    if (rc != MOSQ_ERR_SUCCESS) break;  // not connected after all: stays queued
    ++in_flight_;
    events_sent_.fetch_add(1);
    events_.pop_front();
  }
}

void MqttPublisher::on_event(const Json& event) {
  if (!started_) return;
  {
    std::lock_guard lock(mutex_);
    if (events_.size() >= config_.event_queue) {
      events_.pop_front();  // the oldest goes; the count says so
      events_overflow_.fetch_add(1);
    }
    Json e = event;
    e["robot"] = name_;
    events_.push_back(e.dump());
  }
  pump_events();
}

void MqttPublisher::on_tick(const proto::Telemetry& t) {
  if (!started_) return;
  // Status: what a fleet view lists, published when it changes.
  Json s = facts_;
  s["name"] = name_;
  s["state"] = "online";
  s["mode"] = t.mode;
  s["learning"] = t.learning;
  s["units"] = t.units;
  s["operator"] = t.operator_info ? Json(t.operator_info->name) : Json();
  s["session"] = t.session_id ? Json(*t.session_id) : Json();
  s["estop"] = t.estop;  // telemetry's estop already includes the estop state
  s["fault"] = t.fault ? Json(*t.fault) : Json();
  // The charge in whole per cent: the status changes (and is published)
  // about once a minute while driving, not every tick.
  if (t.battery) {
    s["battery"] = Json{{"level", t.battery->level},
                        {"charge_percent", t.battery->charge ? Json(std::lround(*t.battery->charge * 100.0)) : Json()}};
  } else {
    s["battery"] = Json();
  }
  bool changed = false;
  {
    std::lock_guard lock(mutex_);
    changed = s != status_;
    if (changed) status_ = s;
  }
  const auto now = std::chrono::steady_clock::now();
  bool due = false;
  {
    std::lock_guard lock(mutex_);
    due = now - status_sent_ >= std::chrono::duration<double>(config_.status_interval_s);
  }
  if (changed || due) publish_status();

  if (config_.telemetry_rate_hz <= 0.0) return;
  if (!telemetry_decimator_.take(t.t_s)) return;
  if (!connected_) {
    telemetry_dropped_.fetch_add(1);  // not worth keeping: the next one is newer
    return;
  }
  Json j = proto::to_json(t);
  j["robot"] = name_;
  // Wall-clock hand-over time, so subscribers can measure the broker path.
  j["sent_unix_ms"] = std::chrono::duration_cast<std::chrono::microseconds>(
                          std::chrono::system_clock::now().time_since_epoch()).count() / 1e3;
  const std::string text = j.dump();
  if (mosquitto_publish(mosq_, nullptr, topic("telemetry").c_str(), static_cast<int>(text.size()), text.data(), 0, false) ==
      MOSQ_ERR_SUCCESS) {
    telemetry_sent_.fetch_add(1);
  } else {
    telemetry_dropped_.fetch_add(1);
  }
}

void MqttPublisher::publish_status() {
  std::string text;
  {
    std::lock_guard lock(mutex_);
    if (status_.is_null()) {
      status_ = facts_;
      status_["name"] = name_;
      status_["state"] = "online";
    }
    Json s = status_;
    s["sent_unix_ms"] = std::chrono::duration_cast<std::chrono::milliseconds>(
                            std::chrono::system_clock::now().time_since_epoch()).count();
    text = s.dump();
    status_sent_ = std::chrono::steady_clock::now();
  }
  if (!connected_) return;
  int mid = 0;
  if (mosquitto_publish(mosq_, &mid, topic("status").c_str(), static_cast<int>(text.size()), text.data(), 1, true) ==
      MOSQ_ERR_SUCCESS) {
    std::lock_guard lock(mutex_);
    ++in_flight_;
  }
}

Json MqttPublisher::status_json() const {
  std::lock_guard lock(mutex_);
  return Json{{"broker", broker_text(config_)},
              {"name", name_},
              {"connected", connected_.load()},
              {"connects", connects_.load()},
              {"disconnects", disconnects_.load()},
              {"last_error", last_error_.empty() ? Json() : Json(last_error_)},
              {"telemetry_sent", telemetry_sent_.load()},
              {"telemetry_dropped", telemetry_dropped_.load()},
              {"events_sent", events_sent_.load()},
              {"events_queued", events_.size()},
              {"events_overflow", events_overflow_.load()}};
}

}  // namespace obms

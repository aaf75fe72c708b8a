#pragma once
// Publishing to a fleet broker (proto/MQTT.md) with libmosquitto: status
// (retained, on change and every status_interval_s, with a last will saying
// offline), telemetry (QoS 0, decimated) and events (QoS 1, kept in a
// bounded queue while the broker is away).
//
// Threads: the watchers' thread calls on_tick()/on_event() (handed over by
// the TCP server through a WatcherFeed, once per tick and per event); the
// publisher's own network thread connects, reconnects with exponential
// backoff (whatever the failure: unreachable, refused, dropped, garbage)
// and runs libmosquitto's callbacks. Nothing here
// is on the control thread's path: a slow or absent broker changes nothing
// in the control loop. Control never goes through the broker.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <deque>
#include <condition_variable>
#include <mutex>
#include <thread>
#include <string>

#include "common/result.hpp"
#include "obms/config.hpp"
#include "obms/net/fanout.hpp"
#include "proto/codec.hpp"
#include "proto/messages.hpp"

struct mosquitto;

namespace obms {

class MqttPublisher {
 public:
  /// `facts` (hal, world, ...) go into every status message.
  /// `tick_rate_hz`: the control rate (telemetry is decimated in whole ticks).
  MqttPublisher(const MqttConfig& config, proto::Json facts, double tick_rate_hz);
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  /// Sets up the client and starts connecting in the background. Errors only
  /// for what can never work (TLS files unreadable, library failure); a
  /// broker that is down or refuses is retried and reported in status_json().
  [[nodiscard]] common::Result<void> start();
  /// Publishes status "offline" (reason shutdown), waits up to 1 s for it,
  /// disconnects and stops the network thread.
  void stop();

  /// One tick's telemetry (one thread at a time: the watchers').
  void on_tick(const proto::Telemetry& t);
  /// One protocol event (any thread).
  void on_event(const proto::Json& event);

  /// The robot's name in topics (config or hostname).
  [[nodiscard]] const std::string& name() const noexcept { return name_; }
  /// status.mqtt of the TCP protocol (PROTOCOL.md section 7): connection and counters.
  [[nodiscard]] proto::Json status_json() const;

 private:
  static void on_connect_cb(mosquitto*, void* self, int rc);
  static void on_disconnect_cb(mosquitto*, void* self, int rc);
  static void on_publish_cb(mosquitto*, void* self, int mid);
  enum class Failure { unreachable, dropped, lost };  ///< no TCP link; dropped before CONNACK; lost after it
  void run();                               ///< the network thread: connect, loop, back off, again
  void report_failure(const std::string& why, Failure kind, double delay_s);  ///< rate-limited log
  void pump_events();                       ///< moves queued events to the library while connected (any thread)
  void publish_status();                    ///< io thread or connect callback
  [[nodiscard]] std::string topic(const char* leaf) const;

  const MqttConfig& config_;
  proto::Json facts_;
  std::string name_;
  mosquitto* mosq_ = nullptr;
  std::atomic<bool> connected_{false};
  std::atomic<bool> started_{false};
  std::atomic<bool> stopping_{false};
  std::thread thread_;
  std::condition_variable wake_;            ///< wakes run() from its backoff at stop()
  std::atomic<std::uint64_t> connects_{0}, disconnects_{0}, telemetry_sent_{0}, telemetry_dropped_{0};
  std::atomic<std::uint64_t> events_sent_{0}, events_overflow_{0};
  mutable std::mutex mutex_;                ///< guards the members below
  std::deque<std::string> events_;          ///< waiting for the broker
  std::size_t in_flight_ = 0;               ///< QoS 1 events handed to the library, not yet acknowledged
  std::string last_error_;
  proto::Json status_;                      ///< the last status content (without time)
  std::string status_text_;
  std::chrono::steady_clock::time_point status_sent_{};
  bool connack_ = false;                    ///< this connection was accepted (CONNACK 0)
  bool refused_ = false;                    ///< this connection was refused (CONNACK != 0)
  std::chrono::steady_clock::time_point connack_at_{};
  bool failures_logged_ = false;            ///< a failure was logged (at last_failure_log_)
  std::chrono::steady_clock::time_point last_failure_log_{};
  std::uint64_t failures_unlogged_ = 0;
  RateDecimator telemetry_decimator_;  ///< [mqtt] telemetry_rate_hz out of the control rate
};

}  // namespace obms

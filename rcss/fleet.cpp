#include "rcss/fleet.hpp"

#include <mosquitto.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cstring>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <memory>
#include <map>
#include <mutex>
#include <csignal>
#include <thread>

#include "common/private_file.hpp"
#include "common/text.hpp"
#include "proto/messages.hpp"
#include "proto/text.hpp"
#include "rcss/monitor.hpp"

namespace rcss {

using proto::Json;

namespace {

std::string broker_address(const BrokerOptions& o) { return o.host + ":" + std::to_string(o.port); }

struct Collected {
  std::mutex mutex;
  std::map<std::string, Json> status;  // by robot name
  std::atomic<int> connack{-1};
  std::string prefix;
};

void on_connect(mosquitto* m, void* obj, int rc) {
  auto* c = static_cast<Collected*>(obj);
  c->connack = rc;
  if (rc == 0) mosquitto_subscribe(m, nullptr, (c->prefix + "/+/status").c_str(), 1);
}

void on_message(mosquitto*, void* obj, const mosquitto_message* msg) {
  auto* c = static_cast<Collected*>(obj);
  const std::string topic = msg->topic;
  // <prefix>/<name>/status
  const auto first = c->prefix.size() + 1;
  const auto last = topic.rfind('/');
  if (topic.size() <= first || last == std::string::npos || last <= first) return;
  const std::string name = topic.substr(first, last - first);
  const auto j = Json::parse(std::string(static_cast<const char*>(msg->payload), static_cast<std::size_t>(msg->payloadlen)),
                             nullptr, false);
  if (!j.is_object()) return;  // not ours: ignored
  std::lock_guard lock(c->mutex);
  c->status[name] = j;
}

struct Library {
  Library() { mosquitto_lib_init(); }
  ~Library() { mosquitto_lib_cleanup(); }
};

struct ClientDeleter {
  void operator()(mosquitto* m) const noexcept { mosquitto_destroy(m); }
};
using ClientPtr = std::unique_ptr<mosquitto, ClientDeleter>;

// A client of the broker in `o` with credentials and TLS set, connected
// (blocking), its callbacks given `obj`. Shared by fleet and monitor.
common::Result<ClientPtr> connect_client(const BrokerOptions& o, void* obj,
                                         void (*on_connect)(mosquitto*, void*, int),
                                         void (*on_message)(mosquitto*, void*, const mosquitto_message*)) {
  static Library library;
  ClientPtr m(mosquitto_new(nullptr, true, obj));
  if (!m) return common::fail("internal", "cannot create an MQTT client");
  mosquitto_connect_callback_set(m.get(), on_connect);
  mosquitto_message_callback_set(m.get(), on_message);
  if (!o.username.empty()) {
    std::string password;
    if (!o.password_file.empty()) {
      auto p = common::read_private_file(o.password_file, "--password-file", "usage");
      if (!p) return p.error();
      password = *p;
    }
    mosquitto_username_pw_set(m.get(), o.username.c_str(), password.empty() ? nullptr : password.c_str());
  }
  if (!o.tls_key_file.empty()) COMMON_TRY(common::check_private_file(o.tls_key_file, "--tls-key", "usage"));
  if (!o.tls_ca_file.empty()) {
    const int rc = mosquitto_tls_set(m.get(), o.tls_ca_file.c_str(), nullptr,
                                     o.tls_cert_file.empty() ? nullptr : o.tls_cert_file.c_str(),
                                     o.tls_key_file.empty() ? nullptr : o.tls_key_file.c_str(), nullptr);
    if (rc != MOSQ_ERR_SUCCESS) return common::fail("usage", std::string("--tls-ca: ") + mosquitto_strerror(rc));
  }
  if (const int rc = mosquitto_connect(m.get(), o.host.c_str(), o.port, 10); rc != MOSQ_ERR_SUCCESS) {
    return common::fail("connect_failed", "cannot reach the broker " + broker_address(o) + ": " +
                                              (rc == MOSQ_ERR_ERRNO ? std::string(std::strerror(errno)) : mosquitto_strerror(rc)));
  }
  return m;
}

}  // namespace

common::Result<std::vector<FleetEntry>> read_fleet(const BrokerOptions& o, double wait_s) {
  const std::string broker = broker_address(o);
  Collected c;
  c.prefix = o.topic_prefix;
  auto client = connect_client(o, &c, on_connect, on_message);
  if (!client) return client.error();
  mosquitto* m = client->get();
  int rc = MOSQ_ERR_SUCCESS;
  const auto until = std::chrono::steady_clock::now() + std::chrono::duration<double>(wait_s);
  while (std::chrono::steady_clock::now() < until) {
    rc = mosquitto_loop(m, 50, 1);
    if (c.connack > 0) {
      return common::fail("connect_failed", "the broker " + broker + " refused: " + mosquitto_connack_string(c.connack));
    }
    if (rc != MOSQ_ERR_SUCCESS && rc != MOSQ_ERR_NO_CONN) {
      return common::fail("connect_failed", "lost the broker " + broker + ": " + mosquitto_strerror(rc));
    }
  }
  mosquitto_disconnect(m);
  if (c.connack != 0) return common::fail("connect_failed", "the broker " + broker + " did not answer within " + std::to_string(wait_s) + " s");
  const auto now_ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
  std::vector<FleetEntry> out;
  std::lock_guard lock(c.mutex);
  for (auto& [name, s] : c.status) {
    FleetEntry e{name, s, -1.0};
    if (s.contains("sent_unix_ms") && s["sent_unix_ms"].is_number()) e.seen_ago_s = (now_ms - s["sent_unix_ms"].get<double>()) / 1e3;
    out.push_back(std::move(e));
  }
  return out;
}

namespace {

struct Feed {
  std::mutex mutex;
  std::string prefix, robot;
  std::vector<std::string> telemetry;  // payloads not yet shown
  Json status;
  std::atomic<int> connack{-1};
};

void feed_connect(mosquitto* m, void* obj, int rc) {
  auto* f = static_cast<Feed*>(obj);
  f->connack = rc;
  if (rc != 0) return;
  // Status first: the broker sends its retained copy (with the sonar
  // geometry) before any telemetry, so the first frame already has the angles.
  mosquitto_subscribe(m, nullptr, (f->prefix + "/" + f->robot + "/status").c_str(), 1);
  mosquitto_subscribe(m, nullptr, (f->prefix + "/" + f->robot + "/telemetry").c_str(), 0);
}

void feed_message(mosquitto*, void* obj, const mosquitto_message* msg) {
  auto* f = static_cast<Feed*>(obj);
  const std::string topic = msg->topic;
  std::string payload(static_cast<const char*>(msg->payload), static_cast<std::size_t>(msg->payloadlen));
  std::lock_guard lock(f->mutex);
  if (topic.size() > 10 && topic.compare(topic.size() - 10, 10, "/telemetry") == 0) {
    f->telemetry.push_back(std::move(payload));
  } else {
    auto j = Json::parse(payload, nullptr, false);
    if (j.is_object()) f->status = std::move(j);
  }
}

}  // namespace

common::Result<void> run_broker_monitor(const BrokerOptions& o, const std::string& robot, bool json,
                                        std::optional<std::uint64_t> count, std::FILE* out, int& signal_out) {
  signal_out = 0;
  const std::string broker = broker_address(o);
  Feed f;
  f.prefix = o.topic_prefix;
  f.robot = robot;
  auto client = connect_client(o, &f, feed_connect, feed_message);
  if (!client) return client.error();
  mosquitto* m = client->get();
  // The terminal view of rcss monitor, fed from the broker; Ctrl-C ends it.
  static std::atomic<int> caught{0};
  auto on_signal = +[](int s) { caught = s; };
  caught = 0;
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  const bool ansi = !json && ::isatty(::fileno(out)) != 0;
  MonitorFrame frame;
  frame.address = "mqtt://" + broker + " " + o.topic_prefix + "/" + robot;
  if (ansi) std::fputs("\x1b[2J", out);
  std::uint64_t shown = 0;
  common::Result<void> result;
  while (caught == 0 && (!count || shown < *count)) {
    const int rc = mosquitto_loop(m, 100, 1);
    if (f.connack > 0) {
      result = common::fail("connect_failed", "the broker " + broker + " refused: " + mosquitto_connack_string(f.connack));
      break;
    }
    if (rc != MOSQ_ERR_SUCCESS) {
      frame.link_up = false;
      frame.link_note = std::string("broker: ") + mosquitto_strerror(rc) + ", reconnecting";
      std::this_thread::sleep_for(std::chrono::milliseconds(500));
      mosquitto_reconnect(m);
    }
    std::vector<std::string> batch;
    Json status;
    {
      std::lock_guard lock(f.mutex);
      batch.swap(f.telemetry);
      status = f.status;
    }
    if (status.is_object()) apply_robot_geometry(status, frame);
    const bool online = status.is_object() && status.value("state", std::string()) == "online";
    frame.link_up = rc == MOSQ_ERR_SUCCESS && online;
    if (rc == MOSQ_ERR_SUCCESS) frame.link_note = online ? "" : status.is_object() ? "robot offline (" + status.value("reason", std::string("?")) + ")" : "waiting for the robot's status";
    for (const auto& text : batch) {
      if (count && shown >= *count) break;
      auto j = Json::parse(text, nullptr, false);
      if (!j.is_object()) continue;  // not telemetry: a broker passes on whatever anyone published
      if (json) {
        // Re-encoded rather than passed through: the payload's bytes are
        // the broker's, and must not reach the terminal raw.
        std::fprintf(out, "%s\n", proto::printable_json(j).c_str());
        ++shown;
        continue;
      }
      auto t = proto::telemetry_from_json(j);
      if (!t) continue;
      frame.telemetry = std::move(*t);
      frame.received += 1;
      ++shown;
    }
    if (json) {
      std::fflush(out);
    } else if (!batch.empty() || frame.received == 0) {
      std::fputs(render_frame(frame, ansi).c_str(), out);
      if (!ansi) std::fputs("\n", out);
      std::fflush(out);
    }
  }
  std::signal(SIGINT, old_int);
  std::signal(SIGTERM, old_term);
  signal_out = caught;
  mosquitto_disconnect(m);
  return result;
}

void apply_robot_geometry(const Json& status, MonitorFrame& frame) {
  const auto numbers = [&](const char* key) -> std::optional<std::vector<double>> {
    if (!status.contains("robot") || !status["robot"].is_object()) return std::nullopt;
    const Json& robot = status["robot"];
    if (!robot.contains(key) || !robot[key].is_array()) return std::nullopt;
    std::vector<double> out;
    for (const auto& v : robot[key]) {
      if (!v.is_number()) return std::nullopt;
      out.push_back(v.get<double>());
    }
    return out;
  };
  // An offline status has no robot facts: keep what the online one said.
  if (auto angles = numbers("sonar_angles_deg")) frame.sonar_angles_deg = std::move(*angles);
  if (auto max = numbers("sonar_max_m")) frame.sonar_max_m = std::move(*max);
}

std::string fleet_table(const std::vector<FleetEntry>& fleet) {
  // Every field is the broker's (any client may publish under the prefix):
  // escaped, so a payload cannot put control sequences on the terminal.
  auto text = [](const Json& s, const char* k) -> std::string {
    if (!s.contains(k) || s[k].is_null()) return "-";
    if (s[k].is_string()) return common::escape_text(s[k].get<std::string>());
    if (s[k].is_boolean()) return s[k].get<bool>() ? "on" : "off";
    return proto::printable_json(s[k]);
  };
  std::string out;
  char line[512];
  // The battery column: "83% ok", "9% CRITICAL" (a level to act on in capitals), "-" without one.
  auto battery = [&text](const Json& s) -> std::string {
    if (!s.contains("battery") || !s["battery"].is_object()) return "-";
    const Json& b = s["battery"];
    std::string level = text(b, "level");
    if (level != "ok") {
      for (auto& ch : level) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
    }
    const std::string pct = text(b, "charge_percent");
    return (pct == "-" ? std::string("?") : pct + "%") + " " + level;
  };
  std::snprintf(line, sizeof line, "%-20s %-8s %-11s %-8s %6s %-13s %-20s %7s %s\n", "robot", "state", "mode", "learning",
                "units", "battery", "operator", "session", "last seen");
  out += line;
  for (const auto& e : fleet) {
    const bool offline = e.status.value("state", std::string()) != "online";
    char seen[64] = "-";
    if (e.seen_ago_s >= 0) std::snprintf(seen, sizeof seen, "%.1f s ago", e.seen_ago_s);
    std::string state = offline ? "OFFLINE" : "online";
    if (offline && e.status.contains("reason")) state += " (" + text(e.status, "reason") + ")";
    std::snprintf(line, sizeof line, "%-20s %-8s %-11s %-8s %6s %-13s %-20s %7s %s\n", common::escape_text(e.name).c_str(),
                  state.c_str(), offline ? "-" : text(e.status, "mode").c_str(),
                  offline ? "-" : text(e.status, "learning").c_str(), offline ? "-" : text(e.status, "units").c_str(),
                  offline ? "-" : battery(e.status).c_str(), offline ? "-" : text(e.status, "operator").c_str(),
                  offline ? "-" : text(e.status, "session").c_str(), seen);
    out += line;
  }
  return out;
}

}  // namespace rcss

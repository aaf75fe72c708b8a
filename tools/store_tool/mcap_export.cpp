#include "tools/store_tool/mcap_export.hpp"

#include <cmath>
#include <cstdio>
#include <ctime>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "obms/control/power_monitor.hpp"
#include "obms/net/foxglove_channels.hpp"
#include "obms/net/tick_telemetry.hpp"
#include "ros2/messages.hpp"
#include "store/codec.hpp"
#include "store/mcap_writer.hpp"
#include "store/reader.hpp"
#include "store/robot_json.hpp"

namespace store_tool {

namespace {

using obms::foxglove::Channel;

// The world of a session, when its file can still be read (the session
// keeps the file's path and name, not its contents).
std::optional<sim::World> world_of(const std::string& world_json) {
  const auto j = nlohmann::json::parse(world_json, nullptr, false);
  if (!j.is_object() || !j.contains("file") || !j["file"].is_string()) return std::nullopt;
  const std::string file = j["file"].get<std::string>();
  std::error_code ec;
  if (file.empty() || !std::filesystem::exists(file, ec)) return std::nullopt;
  auto w = sim::load_world(file, sim::WorldCheck{0.0});
  if (!w) return std::nullopt;
  return std::move(*w);
}

// "2026-12-25T08:00:00.123Z" (store::utc_now_iso) -> Unix time [ns]; 0
// when it does not read so (the export then keeps control-clock times).
std::int64_t unix_ns_of_iso(const std::string& iso) {
  std::tm tm{};
  int ms = 0;
  if (std::sscanf(iso.c_str(), "%4d-%2d-%2dT%2d:%2d:%2d.%3dZ", &tm.tm_year, &tm.tm_mon, &tm.tm_mday, &tm.tm_hour,
                  &tm.tm_min, &tm.tm_sec, &ms) != 7) {
    return 0;
  }
  tm.tm_year -= 1900;
  tm.tm_mon -= 1;
  const std::time_t secs = timegm(&tm);
  if (secs <= 0) return 0;
  return static_cast<std::int64_t>(secs) * 1000000000 + static_cast<std::int64_t>(ms) * 1000000;
}

std::int64_t session_unix_ns_at_zero(const store::SessionInfo& info) {
  const std::int64_t start = unix_ns_of_iso(info.start_utc);
  return start == 0 ? 0 : start - info.start_t.count();
}

// Telemetry's `battery` object of each stored sample (schema 6). A sample
// keeps the readings, not what the [power] rules made of them, so the level,
// the reason, the average current and the remaining time are worked out
// again by the daemon's own PowerMonitor, fed the samples in tick order on
// their control-clock times: what a live client saw, when the session ran
// with the default [power] (the session does not record its [power]).
class StoredBattery {
 public:
  StoredBattery() : monitor_(obms::PowerConfig{}) {}
  /// None for a sample without a battery (battery_present 0, or NULL in
  /// rows older than schema 6): no message, as live.
  std::optional<proto::BatteryInfo> next(const store::Sample& s) {
    const hal::BatteryState& battery = s.frame.battery;
    if (!battery.present) return std::nullopt;
    monitor_.update(battery, s.frame.t);
    const obms::PowerStatus& p = monitor_.status();
    const auto finite = [](double v) { return std::isfinite(v) ? std::optional<double>(v) : std::nullopt; };
    proto::BatteryInfo b;
    b.level = obms::to_string(p.level);
    b.voltage_v = finite(battery.voltage_v);
    b.current_a = finite(battery.current_a);
    b.charge = finite(battery.charge_fraction);
    if (battery.temperature_c) b.temperature_c = finite(*battery.temperature_c);
    b.average_current_a = p.average_current_a;
    b.remaining_s = p.remaining_s;
    if (!p.reason_view().empty()) b.reason = std::string(p.reason_view());
    return b;
  }

 private:
  obms::PowerMonitor monitor_;
};

// The pinhole of a stored frame (its own size; zeros when not recorded).
template <typename Facts>
Facts camera_facts_of(const store::FrameRecord& f) {
  Facts cam;
  cam.width = f.width;
  cam.height = f.height;
  if (f.intrinsics) {
    cam.fx_px = (*f.intrinsics)[0];
    cam.fy_px = (*f.intrinsics)[1];
    cam.cx_px = (*f.intrinsics)[2];
    cam.cy_px = (*f.intrinsics)[3];
  }
  return cam;
}

}  // namespace

namespace {

// The ros2 profile: each ROS 2 topic obms publishes live, one channel per
// topic with its type's ros2msg definition, the messages' CDR bytes as a
// ROS 2 node would have received them.
common::Result<McapExport> export_ros2(store::Reader& reader, const store::SessionInfo& info, store::SessionId id,
                                       std::size_t chunk_bytes, store::McapCompression compression) {
  ros2::Facts facts;
  if (auto robot = store::robot_from_json(info.robot_json)) facts.robot = *robot;
  facts.world_known = true;  // world -> odom wherever a sample has its truth
  // The camera's topics when the session recorded frames (schema 6).
  auto frames = reader.frames(id);
  if (!frames) return frames.error();
  if (!frames->empty()) facts.camera = camera_facts_of<ros2::CameraFacts>(frames->front().frame);
  const std::int64_t unix_zero = session_unix_ns_at_zero(info);
  store::McapWriter mcap("ros2", "obms-store", chunk_bytes, compression);
  std::map<std::string, std::uint16_t> schemas, channels;
  for (const ros2::Topic& t : ros2::topics(facts)) {
    auto [it, added] = schemas.try_emplace(t.type, 0);
    if (added) it->second = mcap.add_schema(t.type, "ros2msg", ros2::msg_definition(t.type));
    channels[t.name] = mcap.add_channel(it->second, t.name, "cdr", {{"obms.session", std::to_string(id)}});
  }
  McapExport out;
  auto samples = reader.samples(id);
  if (!samples) return samples.error();
  std::string last_mode;
  bool first = true;
  // /battery_state only once a sample has a battery, so a session without
  // one (or from before schema 6) lists no empty topic: its channel is
  // added with its first message (MCAP allows a channel anywhere before
  // its messages).
  facts.battery = true;
  auto add = [&](const ros2::Message& m, std::uint64_t ns) {
    auto it = channels.find(m.topic);
    if (it == channels.end() && m.topic == ros2::kBatteryTopic) {
      const std::string type = "sensor_msgs/msg/BatteryState";
      const auto schema = mcap.add_schema(type, "ros2msg", ros2::msg_definition(type));
      it = channels.emplace(m.topic, mcap.add_channel(schema, m.topic, "cdr", {{"obms.session", std::to_string(id)}})).first;
    }
    if (it != channels.end()) mcap.add_message(it->second, ns, ns, m.cdr);
  };
  StoredBattery battery;
  auto visited = samples->for_each([&](const store::Sample& s) {
    proto::Telemetry t = obms::tick_telemetry(obms::tick_record_of(s));
    t.battery = battery.next(s);
    const std::int64_t stamp = ros2::unix_ns_of(t.t_s, unix_zero);
    const std::uint64_t ns = stamp > 0 ? static_cast<std::uint64_t>(stamp) : 0;
    if (first) add(ros2::static_tf_message(facts, stamp), ns);  // as latched: at the start
    first = false;
    if (t.mode != last_mode) {
      last_mode = t.mode;
      add(ros2::mode_message(t.mode), ns);
    }
    for (const ros2::Message& m : ros2::tick_messages(t, facts, stamp)) add(m, ns);
    ++out.samples;
  });
  if (!visited) return visited.error();
  // Each recorded frame at its capture time, as the live publisher writes
  // it: the image and its CameraInfo (the frame's own size and pinhole),
  // both stamped with the Unix time of the capture.
  for (const auto& row : *frames) {
    const store::FrameRecord& f = row.frame;
    if (f.format != "jpeg") continue;  // CompressedImage's format names what obms writes
    const std::int64_t stamp = ros2::unix_ns_of(common::to_seconds(f.capture_t), unix_zero);
    const std::uint64_t ns = stamp > 0 ? static_cast<std::uint64_t>(stamp) : 0;
    add({std::string(ros2::kImageTopic), ros2::compressed_image_cdr(f.data, stamp)}, ns);
    add({std::string(ros2::kCameraInfoTopic), ros2::camera_info_cdr(camera_facts_of<ros2::CameraFacts>(f), stamp)}, ns);
    ++out.frames;
  }
  for (const auto& [topic, channel_id] : channels) {
    const auto it = mcap.message_counts().find(channel_id);
    out.per_topic[topic] = it == mcap.message_counts().end() ? 0 : it->second;
  }
  out.bytes = mcap.finish();
  return out;
}

}  // namespace

common::Result<McapExport> export_mcap(const std::string& db, store::SessionId id, std::size_t chunk_bytes,
                                       McapProfile profile, store::McapCompression compression) {
  auto reader = store::Reader::open(db);
  if (!reader) return reader.error();
  auto info = reader->session(id);
  if (!info) return info.error();
  if (profile == McapProfile::ros2) return export_ros2(*reader, *info, id, chunk_bytes, compression);
  obms::foxglove::BridgeFacts facts;
  if (auto robot = store::robot_from_json(info->robot_json)) facts.robot = *robot;
  facts.world = world_of(info->world_json);
  // Wall-clock times, as the live bridge: the session's start in UTC (to
  // the millisecond) minus its control-clock start.
  facts.unix_ns_at_zero = session_unix_ns_at_zero(*info);

  // Camera frames (schema 6): /obms/camera and its calibration, from the
  // first frame's size and pinhole. The mount was not recorded, so /tf has
  // no base_link -> camera in an export.
  auto frames = reader->frames(id);
  if (!frames) return frames.error();
  if (!frames->empty()) facts.camera = camera_facts_of<obms::foxglove::CameraFacts>(frames->front().frame);

  store::McapWriter mcap("", "obms-store", chunk_bytes, compression);
  std::map<Channel, std::uint16_t> ids;
  std::map<Channel, std::string> topics;
  for (const auto& c : obms::foxglove::channels(facts)) {
    const auto schema = mcap.add_schema(c.schema_name, "jsonschema", c.schema);
    ids[c.id] = mcap.add_channel(schema, c.topic, "json", {{"obms.session", std::to_string(id)}});
    topics[c.id] = c.topic;
  }
  McapExport out;
  auto samples = reader->samples(id);
  if (!samples) return samples.error();
  double last_world_t = -1e9;
  StoredBattery battery;
  auto visited = samples->for_each([&](const store::Sample& s) {
    // The telemetry a live client saw for this tick, from what the store
    // keeps (the live encoder's builder; the fields a sample lacks default),
    // with its battery object for /obms/battery (none: no message).
    proto::Telemetry t = obms::tick_telemetry(obms::tick_record_of(s));
    t.battery = battery.next(s);
    const bool with_world = t.t_s - last_world_t >= 1.0;  // as the bridge: once a second
    if (with_world) last_world_t = t.t_s;
    for (const auto& [channel, channel_id] : ids) {
      if (channel == Channel::log) continue;
      const auto m = obms::foxglove::tick_message(channel, t, facts, with_world);
      if (m.is_null()) continue;
      const auto ns = obms::foxglove::log_time_ns(t.t_s, facts);
      mcap.add_message(channel_id, ns, ns, m.dump());
    }
    ++out.samples;
  });
  if (!visited) return visited.error();
  // Each recorded frame at its capture time, as the live bridge sends it,
  // with the calibration beside it (CompressedImage's frame_id "camera").
  for (const auto& row : *frames) {
    const store::FrameRecord& f = row.frame;
    if (f.format != "jpeg") continue;  // foxglove.CompressedImage's format names what obms writes
    const double t_s = common::to_seconds(f.capture_t);
    const auto ns = obms::foxglove::log_time_ns(t_s, facts);
    mcap.add_message(ids[Channel::camera], ns, ns,
                     obms::foxglove::camera_message(t_s, f.data, facts.unix_ns_at_zero).dump());
    const auto cam = camera_facts_of<obms::foxglove::CameraFacts>(f);
    mcap.add_message(ids[Channel::camera_calibration], ns, ns,
                     obms::foxglove::calibration_message(t_s, cam, facts.unix_ns_at_zero).dump());
    ++out.frames;
  }
  auto events = reader->events(id);
  if (!events) return events.error();
  for (const auto& e : *events) {
    auto detail = nlohmann::json::parse(e.detail_json, nullptr, false);
    nlohmann::json event{{"type", "event"}, {"event", e.kind}};
    if (detail.is_object()) {
      for (auto& [k, v] : detail.items())
        if (k != "type" && k != "event") event[k] = v;
    }
    if (e.tick) event["tick"] = *e.tick;
    const double t_s = common::to_seconds(e.t);
    const auto ns = obms::foxglove::log_time_ns(t_s, facts);
    mcap.add_message(ids[Channel::log], ns, ns, obms::foxglove::log_message(event, t_s, facts.unix_ns_at_zero).dump());
    ++out.events;
  }
  // Episodes (schema 4) as the live `episode` events (PROTOCOL.md section 9):
  // a start and, once ended, an end, on the log channel.
  auto episodes = reader->episodes(id);
  if (!episodes) return episodes.error();
  for (const auto& e : *episodes) {
    auto put = [&](bool end) {
      nlohmann::json event{{"type", "event"},
                           {"event", "episode"},
                           {"action", end ? "end" : "start"},
                           {"id", e.id},
                           {"kind", e.kind},
                           {"parent", e.parent_id ? nlohmann::json(*e.parent_id) : nlohmann::json(nullptr)},
                           {"start_tick", e.start_tick},
                           {"end_tick", end ? nlohmann::json(*e.end_tick) : nlohmann::json(nullptr)},
                           {"outcome", end ? nlohmann::json(e.outcome) : nlohmann::json(nullptr)},
                           {"reason", end ? e.reason : std::string()},
                           {"discarded", end && e.discarded},
                           {"units", end ? e.units_end.value_or(e.units_start) : e.units_start},
                           {"tick", end ? *e.end_tick : e.start_tick}};
      const double t_s = common::to_seconds(end ? *e.end_t : e.start_t);
      const auto ns = obms::foxglove::to_ns(t_s);
      mcap.add_message(ids[Channel::log], ns, ns, obms::foxglove::log_message(event, t_s).dump());
      ++out.events;
    };
    put(false);
    if (e.end_tick && e.end_t) put(true);
  }
  for (const auto& [channel, channel_id] : ids) {
    const auto it = mcap.message_counts().find(channel_id);
    out.per_topic[topics[channel]] = it == mcap.message_counts().end() ? 0 : it->second;
  }
  out.bytes = mcap.finish();
  return out;
}

}  // namespace store_tool

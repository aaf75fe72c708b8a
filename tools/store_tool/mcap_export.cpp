#include "tools/store_tool/mcap_export.hpp"

#include <cmath>
#include <filesystem>
#include <numbers>

#include <nlohmann/json.hpp>

#include "obms/net/foxglove_channels.hpp"
#include "store/codec.hpp"
#include "store/mcap_writer.hpp"
#include "store/reader.hpp"
#include "store/robot_json.hpp"

namespace store_tool {

namespace {

using obms::foxglove::Channel;
constexpr double kRadToDeg = 180.0 / std::numbers::pi;

proto::PlanarPose planar(const hal::Pose2D& p) { return {p.x_m, p.y_m, p.heading_rad * kRadToDeg}; }

// The telemetry a live client saw for this tick, from what the store keeps
// (PROTOCOL.md section 8 fields the samples table has; the rest default).
proto::Telemetry telemetry_of(const store::Sample& s) {
  proto::Telemetry t;
  t.t_s = common::to_seconds(s.frame.t);
  t.tick = s.tick;
  t.mode = std::string(store::codec::mode_view(s.mode));
  t.learning = s.learning;
  t.sonar_m.assign(s.frame.sonar_range_m.begin(), s.frame.sonar_range_m.begin() + static_cast<long>(s.frame.sonar_count));
  t.heading_deg = s.frame.compass_heading_deg;
  t.caster_deg = s.frame.caster_angle_deg;
  t.wheel_cmd_rad_s = {s.wheel_cmd.left_rad_s, s.wheel_cmd.right_rad_s};
  t.wheel_meas_rad_s = {s.frame.wheel_speed_rad_s[0], s.frame.wheel_speed_rad_s[1]};
  if (s.operator_cmd) t.operator_cmd_rad_s = std::array<double, 2>{s.operator_cmd->left_rad_s, s.operator_cmd->right_rad_s};
  t.learner_out_rad_s = s.learner_out_rad_s;
  t.bumpers = s.frame.bumper_bits;
  t.estop = s.frame.estop;
  t.units = s.units;
  if (s.pose) t.pose = planar(*s.pose);
  if (s.frame.truth) t.truth = planar(*s.frame.truth);
  return t;
}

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

}  // namespace

common::Result<McapExport> export_mcap(const std::string& db, store::SessionId id, std::size_t chunk_bytes) {
  auto reader = store::Reader::open(db);
  if (!reader) return reader.error();
  auto info = reader->session(id);
  if (!info) return info.error();
  obms::foxglove::BridgeFacts facts;
  if (auto robot = store::robot_from_json(info->robot_json)) facts.robot = *robot;
  facts.world = world_of(info->world_json);

  store::McapWriter mcap("", "obms-store", chunk_bytes);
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
  auto visited = samples->for_each([&](const store::Sample& s) {
    const proto::Telemetry t = telemetry_of(s);
    const bool with_world = t.t_s - last_world_t >= 1.0;  // as the bridge: once a second
    if (with_world) last_world_t = t.t_s;
    for (const auto& [channel, channel_id] : ids) {
      if (channel == Channel::log) continue;
      const auto m = obms::foxglove::tick_message(channel, t, facts, with_world);
      if (m.is_null()) continue;
      const auto ns = obms::foxglove::to_ns(t.t_s);
      mcap.add_message(channel_id, ns, ns, m.dump());
    }
    ++out.samples;
  });
  if (!visited) return visited.error();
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
    const auto ns = obms::foxglove::to_ns(t_s);
    mcap.add_message(ids[Channel::log], ns, ns, obms::foxglove::log_message(event, t_s).dump());
    ++out.events;
  }
  for (const auto& [channel, channel_id] : ids) {
    const auto it = mcap.message_counts().find(channel_id);
    out.per_topic[topics[channel]] = it == mcap.message_counts().end() ? 0 : it->second;
  }
  out.bytes = mcap.finish();
  return out;
}

}  // namespace store_tool

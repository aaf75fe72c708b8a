#include "tools/store_tool/mcap_export.hpp"

#include <filesystem>

#include <nlohmann/json.hpp>

#include "obms/net/foxglove_channels.hpp"
#include "obms/net/tick_telemetry.hpp"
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
    // The telemetry a live client saw for this tick, from what the store
    // keeps (the live encoder's builder; the fields a sample lacks default).
    const proto::Telemetry t = obms::tick_telemetry(obms::tick_record_of(s));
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

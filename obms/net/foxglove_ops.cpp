#include "obms/net/foxglove_ops.hpp"

namespace obms::foxglove {

using proto::Json;

namespace {

StatusReply error(std::string message) { return StatusReply{2, std::move(message)}; }

void parse_subscribe(const Json& j, const std::vector<ChannelSpec>& channels, ClientOp& op) {
  const auto subs = j.find("subscriptions");
  if (subs == j.end() || !subs->is_array()) {
    op.statuses.push_back(error("subscribe: 'subscriptions' must be an array"));
    return;
  }
  for (const auto& s : *subs) {
    const bool object = s.is_object();
    const auto id = object ? s.find("id") : s.end();
    const auto ch = object ? s.find("channelId") : s.end();
    if (!object || id == s.end() || ch == s.end() || !id->is_number_unsigned() || !ch->is_number_unsigned() ||
        id->get<std::uint64_t>() > 0xffffffffu) {
      op.statuses.push_back(error("subscribe: each subscription needs integer 'id' (0..2^32-1) and 'channelId'"));
      continue;
    }
    const std::uint64_t channel = ch->get<std::uint64_t>();
    bool known = false;
    for (const auto& c : channels) known = known || static_cast<std::uint64_t>(c.id) == channel;
    if (!known) {
      op.statuses.push_back(error("subscribe: channel " + std::to_string(channel) + " is not advertised"));
      continue;
    }
    op.subscribe.emplace_back(static_cast<std::uint32_t>(id->get<std::uint64_t>()), static_cast<Channel>(channel));
  }
}

void parse_unsubscribe(const Json& j, ClientOp& op) {
  const auto ids = j.find("subscriptionIds");
  if (ids == j.end() || !ids->is_array()) {
    op.statuses.push_back(error("unsubscribe: 'subscriptionIds' must be an array"));
    return;
  }
  for (const auto& id : *ids) {
    if (!id.is_number_unsigned() || id.get<std::uint64_t>() > 0xffffffffu) {
      op.statuses.push_back(StatusReply{1, "unsubscribe: no subscription " + id.dump()});
      continue;
    }
    op.unsubscribe.push_back(static_cast<std::uint32_t>(id.get<std::uint64_t>()));
  }
}

}  // namespace

ClientOp parse_client_text(std::string_view text, const std::vector<ChannelSpec>& channels, bool estop_offered) {
  ClientOp op;
  const Json j = Json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    op.statuses.push_back(error("malformed message: not a JSON object"));
    return op;
  }
  const auto name = j.find("op");
  if (name == j.end() || !name->is_string()) {
    op.statuses.push_back(error("malformed message: no string field 'op'"));
    return op;
  }
  const std::string& o = name->get_ref<const std::string&>();
  if (o == "subscribe") {
    parse_subscribe(j, channels, op);
  } else if (o == "unsubscribe") {
    parse_unsubscribe(j, op);
  } else if (o == "obms.estop") {
    if (estop_offered) {
      op.estop = true;
    } else {
      op.statuses.push_back(error("obms.estop: not offered by this server: the bridge has no authentication, so it "
                                  "offers the e-stop only when it listens on loopback ([foxglove] listen) and "
                                  "monitors may stop the robot ([server] monitor_may_estop)"));
    }
  } else {
    // The name is echoed, bounded: a client may send a megabyte of op.
    const std::string shown = o.size() > 64 ? o.substr(0, 64) + "..." : o;
    op.statuses.push_back(error("operation '" + shown +
                                "' is not supported: this server is monitor-only and supports subscribe and "
                                "unsubscribe (capabilities: none)"));
  }
  return op;
}

StatusReply binary_frame_status() {
  return error("binary client messages are not accepted: this server is monitor-only (no clientPublish)");
}

std::string status_text(const StatusReply& status) {
  // replace: a cut multi-byte character of a client's op name must not throw.
  return Json{{"op", "status"}, {"level", status.level}, {"message", status.message}}.dump(
      -1, ' ', false, Json::error_handler_t::replace);
}

}  // namespace obms::foxglove

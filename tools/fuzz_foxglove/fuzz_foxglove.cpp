// libFuzzer target for the Foxglove bridge's handling of client frames
// (obms/net/foxglove_ops.hpp, proto/FOXGLOVE.md): any text must give a parsed
// operation without crashing or throwing, every bad part a status with a
// message, only advertised channels subscribed, and every status encodable
// as the JSON the bridge sends. Replay: build/bin/fuzz_foxglove-replay FILES.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "obms/net/foxglove_ops.hpp"
#include "tools/fuzz_common/fuzz_check.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const auto channels = [] {
    obms::foxglove::BridgeFacts facts;
    facts.world = sim::World{};
    return obms::foxglove::channels(facts);
  }();
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  const auto op = obms::foxglove::parse_client_text(text, channels);
  for (const auto& [sub, ch] : op.subscribe) {
    bool advertised = false;
    for (const auto& c : channels) advertised = advertised || c.id == ch;
    fuzz::require(advertised, "subscribed a channel that is not advertised");
  }
  fuzz::require(!op.subscribe.empty() || !op.unsubscribe.empty() || !op.statuses.empty() ||
                 text.find("subscri") != std::string_view::npos,
             "a frame that is neither subscribe nor unsubscribe got no status");
  for (const auto& st : op.statuses) {
    fuzz::require(!st.message.empty() && st.level >= 0 && st.level <= 2, "a status without a message or level");
    const auto json = obms::foxglove::status_text(st);
    fuzz::require(json.find("\"op\":\"status\"") != std::string::npos, "status text is not a status op");
  }
  return 0;
}

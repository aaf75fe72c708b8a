// libFuzzer target for the strict model file decoder (learn::model_from_string,
// learn/README.md "Model file format"). Oracles (abort on violation):
//  - a rejected file gets code "bad_model" or "bad_version" and a message,
//    never an exception, crash or huge allocation;
//  - an accepted model encodes again (model_to_string succeeds), and the text
//    it encodes to decodes to a model that encodes to the very same text:
//    decode -> encode -> decode -> encode is a fixed point, so nothing read is
//    lost or changed by a save (the format promises bit-exact doubles);
//  - the decoded network's dimensions agree with its normalisation.
#include <cstdint>
#include <string>
#include <string_view>

#include "learn/model.hpp"
#include "tools/fuzz_common/fuzz_check.hpp"

using fuzz::require;

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto model = learn::model_from_string(text);
  if (!model) {
    const auto& e = model.error();
    require(e.code == "bad_model" || e.code == "bad_version", "a rejected model has code bad_model/bad_version");
    require(!e.message.empty(), "a rejected model has a message");
    return 0;
  }
  require(model->normalization.network_input_dim() == model->network.input_dim() &&
              model->normalization.output_dim() == model->network.output_dim(),
          "normalisation matches the network");
  auto first = learn::model_to_string(*model);
  require(static_cast<bool>(first), "an accepted model encodes");
  auto again = learn::model_from_string(*first);
  if (!again) std::fprintf(stderr, "re-decode failed: %s\n", again.error().message.c_str());
  require(static_cast<bool>(again), "an encoded model decodes");
  require(again->network.units() == model->network.units(), "units survive a round trip");
  auto second = learn::model_to_string(*again);
  require(static_cast<bool>(second) && *second == *first, "decode/encode is a fixed point");
  return 0;
}

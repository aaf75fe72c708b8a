#pragma once
// A trained network with its scaling and free-form metadata, and its file
// format (learn/README.md, "Model file format"): versioned JSON, arrays as
// base64 of little-endian IEEE-754 doubles, so a round trip is bit-exact.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "learn/normalization.hpp"
#include "learn/ran.hpp"

namespace learn {

/// Name and version written into every model file.
inline constexpr std::string_view kModelFormat = "obms-ran-model";
/// The highest version read and written. 2: the teach options; 3: a mirror
/// with negate_inputs (a compass), written only then, so that a reader of
/// version 2 refuses such a file instead of mirroring it without the signs.
/// Versions 1 and 2 still load.
inline constexpr int kModelVersion = 3;
/// What a model without mirror signs is written as: every version 2 reader loads it.
inline constexpr int kModelVersionWithoutSigns = 2;

/// Mirrored demonstrations: every training observation is also learned
/// reflected left-right, network input i taking the value of input
/// inputs[i] and output j of outputs[j] (a sonar ring symmetric about the
/// robot's axis: sonar i <-> sonar D-1-i, left wheel <-> right wheel), and
/// then the inputs listed in negate_inputs changing sign (a compass: the
/// world reflected about its x axis turns heading a into -a, so the raw
/// angle and the sine change sign and the cosine does not).
/// Empty = off. Each map is a permutation that is its own inverse, and a
/// negated input is one the permutation keeps in place, so that mirroring
/// twice gives the observation back.
struct Mirror {
  std::vector<std::uint32_t> inputs;   ///< size D or empty
  std::vector<std::uint32_t> outputs;  ///< size K or empty
  std::vector<std::uint32_t> negate_inputs;  ///< strictly increasing network input indices, each with inputs[i] == i
  [[nodiscard]] bool enabled() const noexcept { return !inputs.empty(); }
  friend bool operator==(const Mirror&, const Mirror&) = default;
};

/// A network as stored and run: the RBF network, how physical values map to
/// its inputs and outputs, and metadata the learner does not interpret.
struct Model {
  Ran network;                  ///< the network, in normalised space
  Normalization normalization;  ///< network_input_dim() == network.input_dim()
  nlohmann::json meta = nlohmann::json::object();  ///< free-form: robot, world, sessions, ...
  Mirror mirror;                ///< mirrored demonstrations (off when empty)
};

/// Who wrote a model file and from what: the daemon's `meta` of a saved
/// model (learn/README.md "Model file"), set without building JSON there.
struct ModelProvenance {
  std::string saved_by;              ///< the program, e.g. "obms"
  std::string inputs;                ///< the input kind, e.g. "sonar+compass"
  std::uint64_t tick = 0;            ///< the control tick it was saved at
  std::optional<std::string> world;  ///< the simulated world's name, if any
};
/// Replaces `model.meta` with the provenance's fields (saved_by, inputs, tick, world).
void set_provenance(Model& model, const ModelProvenance& p);

/// Checks a mirror map against D inputs and K outputs: empty, or both maps
/// are involutive permutations of the right sizes ("bad_model" otherwise).
common::Result<void> validate_mirror(const Mirror& mirror, std::size_t inputs, std::size_t outputs);

/// One training observation as every trainer applies it (obms online,
/// retraining, `ran train`): network.learn(x, y), then, with a mirror and if
/// the observation was selected, the reflected observation
/// (Ran::learn_companion: the selection gate judges only the observations).
/// `prediction` (optional) gets the prediction for x before the step.
/// Never allocates (D, K <= 64 use the stack; larger
/// networks cannot be mirrored).
StepInfo train(Model& model, std::span<const double> x, std::span<const double> y,
               std::span<double> prediction = {}) noexcept;

/// Model -> JSON document (the file contents). Fails ("bad_model") only if
/// the normalisation does not match the network's dimensions or the mirror
/// is not valid for them (validate_mirror), so what it writes loads again.
common::Result<nlohmann::json> model_to_json(const Model& model);
/// JSON document -> Model; every field checked, errors "bad_model" name the
/// field. Nothing half-loaded: either a complete Model or an error.
common::Result<Model> model_from_json(const nlohmann::json& doc);
/// Text forms of the same (what load/save read and write).
common::Result<std::string> model_to_string(const Model& model);
common::Result<Model> model_from_string(std::string_view text);

/// Read a model file. Errors: "io" (cannot read), "bad_model" (not JSON,
/// truncated, wrong format/version, wrong dimension, non-finite, missing
/// field); the message starts with the path.
common::Result<Model> load_model(const std::filesystem::path& path);
/// Write atomically: temporary file in the same directory, fsync, rename over
/// `path`, fsync the directory. On error the old file is untouched.
common::Result<void> save_model(const Model& model, const std::filesystem::path& path);

/// The temporary files save_model leaves behind when the process dies
/// between creating and renaming one (`.NAME.tmp-XXXXXX` in `dir`), last
/// modified at least `min_age` ago. The age keeps a save in progress in
/// another process (experiment, ran) safe: a save takes milliseconds.
/// Removes them and returns their paths; a missing `dir` is no error.
common::Result<std::vector<std::filesystem::path>> remove_stale_temporaries(
    const std::filesystem::path& dir, std::chrono::seconds min_age = std::chrono::seconds(60));

}  // namespace learn

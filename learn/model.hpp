#pragma once
// A trained network with its scaling and free-form metadata, and its file
// format (learn/README.md, "Model file format"): versioned JSON, arrays as
// base64 of little-endian IEEE-754 doubles, so a round trip is bit-exact.

#include <filesystem>

#include <nlohmann/json.hpp>

#include "common/result.hpp"
#include "learn/normalization.hpp"
#include "learn/ran.hpp"

namespace learn {

/// Name and version written into every model file.
inline constexpr std::string_view kModelFormat = "obms-ran-model";
inline constexpr int kModelVersion = 1;

/// A network as stored and run: the RBF network, how physical values map to
/// its inputs and outputs, and metadata the learner does not interpret.
struct Model {
  Ran network;                  ///< the network, in normalised space
  Normalization normalization;  ///< network_input_dim() == network.input_dim()
  nlohmann::json meta = nlohmann::json::object();  ///< free-form: robot, world, sessions, ...
};

/// Model -> JSON document (the file contents). Fails only if the
/// normalisation does not match the network's dimensions.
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

}  // namespace learn

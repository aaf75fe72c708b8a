#pragma once
// Offline retraining of the RAN network from logged sessions (issue 6).
//
// What is replayed, exactly: for each session in the order given, the
// samples with learning = 1 in tick order. Each one is one observation
//   x = normalization.encode_inputs(physical inputs of sample.frame)
//   y = normalization.encode_outputs(sample.taught_cmd, or sample.operator_cmd
//       when the sample has none)
// where the physical inputs are taken by the model's input channel names
// ("sonar_<i>_m" -> frame.sonar_range_m[i], "compass_deg",
// "compass_from_start_deg" -> the compass minus the session's current
// reference heading, "caster_deg", "extra_<i>"), and a sample whose encoding fails (a non-finite reading, or
// no operator command) is skipped, as the online learner skips it. The
// taught command (samples.taught_*, schema 5) is what the online learner
// learned ([learning] target: the command after the speed clip and slew
// limit by default); files older than schema 5 do not hold it, and their
// learner learned the command as sent, which is what retrain learns then.
//
// Where it starts: sessions.learner_json of the first session holds the
// learner as it was when that session started (a learn/ model document:
// parameters, normalisation and network, fresh or loaded). With no parameter
// override, retraining starts from exactly that state and so reproduces the
// network learned online bit for bit. With other parameters the recorded
// network is continued under them (Ran::from_state), or a fresh network with
// the recorded normalisation is used when `fresh` is set or the recorded
// network is empty.
//
// Mid-session changes: an event of kind "model" whose detail has a "learner"
// member (a learn/ model document, as text or object) replaces the network
// before the sample of the event's tick, as a reset or a load did online.
// An event of kind "model" with detail {"action": "consolidate"} refits the
// retrained network's output layer (learn::Ran::consolidate) before that
// tick's sample, as model_consolidate did online; with the recorded
// parameters this reproduces the online network bit for bit. Every sample is
// learned through learn::train, so a recorded mirror map applies too; a
// recorded load or reset brings its own model's mirror map, as it did online.
// An event of kind "model" with detail {"action": "compass_reference",
// "heading_deg": h} makes h the heading "compass_from_start_deg" is measured
// from, from the sample of its tick on (obms records one at every run's
// first frame, and one when a session opens while a reference is in
// force). An event applies before every sample whose tick is >= its own. A
// learning sample of a model with that input and no such event before it
// in its session is an error (no_reference), not a guess.

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "common/result.hpp"
#include "learn/model.hpp"
#include "store/store.hpp"

namespace store {

/// What to retrain and how.
struct RetrainRequest {
  std::vector<SessionId> sessions;        ///< in training order; at least one
  std::optional<learn::RanParams> params; ///< none: the recorded parameters
  bool fresh = false;                     ///< ignore the recorded network, start empty
  bool consolidate = false;               ///< after the last session, refit the output layer (Ran::consolidate)
};

/// The outcome.
struct RetrainResult {
  learn::Model model;              ///< trained model; meta names the database and sessions
  std::uint64_t observations = 0;  ///< samples learned from
  std::uint64_t skipped = 0;       ///< learning samples that could not be encoded
  std::uint64_t resets = 0;        ///< "model" events applied
  std::uint64_t consolidations = 0;  ///< refits applied (recorded "consolidate" events, and the final one if asked)
};

/// Retrains from the database at `path`. Errors name the file and session:
/// no_session, no_samples (no learning sample could be trained: no model),
/// no_learner (learner_json missing or not a model), bad_model (also: a
/// later session recorded with other inputs than the first), bad_param,
/// bad_channel (an input name retrain does not know), bad_event (a
/// compass_reference without a finite heading_deg), no_reference (a sample
/// measured from the run's start with no compass_reference before it), db_*.
common::Result<RetrainResult> retrain(const std::string& path, const RetrainRequest& request);

/// The physical inputs of `frame` for `normalization`'s input channels, by
/// name (see above). Returns the count, or 0 for an unknown channel name.
std::size_t physical_inputs_by_name(const learn::Normalization& normalization, const hal::SensorFrame& frame,
                                    std::span<double> out, double compass_reference_deg = 0.0) noexcept;

}  // namespace store

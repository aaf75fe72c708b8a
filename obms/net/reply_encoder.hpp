#pragma once
// The wire form of the control thread's typed answers (obms/control/
// replies.hpp): the `result` object of each reply, and the error line, as
// PROTOCOL.md section 7 gives them. The io thread is the only caller, so
// every protocol field name of a reply is written here and nowhere else.

#include <cstddef>
#include <optional>
#include <string_view>

#include "obms/blackboard.hpp"
#include "obms/config.hpp"
#include "obms/control/replies.hpp"
#include "proto/codec.hpp"

namespace obms {

/// What the encoding needs beyond the answer: settings of the daemon.
struct ReplyContext {
  std::string_view preset;              ///< [learning.ran] preset (the model object's "preset")
  proto::Json compass_reference;        ///< compass_reference_json() of [learning]
  std::size_t max_line_bytes = 65536;   ///< [server] max_line_bytes: session_list fits in one line
};

/// The context of a daemon running `config` (the server's, and the test harness's).
[[nodiscard]] ReplyContext reply_context_for(const Config& config);

/// The `teaching` object of status and set_learning (PROTOCOL.md section
/// 7): settings, sigma/bound in rad/s, and whether a perturbation was added
/// on the last tick.
[[nodiscard]] proto::Json teaching_json(const TeachingSettings& t, bool active);
[[nodiscard]] inline proto::Json teaching_json(const Snapshot& s) {
  return teaching_json(s.teaching, s.perturbation.has_value());
}

/// status.store.
[[nodiscard]] proto::Json store_status_json(const StoreStatus& s);
/// An episode (episode_start/episode_end results; PROTOCOL.md section 7.2).
[[nodiscard]] proto::Json episode_json(const EpisodeRecord& e);
/// The episode counts (status.episodes and the episode results' `counts`).
[[nodiscard]] proto::Json episode_counts_json(const EpisodeCounts& c);
/// status.episode: the open episode, or null.
[[nodiscard]] proto::Json open_episode_json(const OpenEpisode& e);

/// The model object: model_info's result, status.model and the model requests' replies.
[[nodiscard]] proto::Json model_json(const ModelSummary& m, const ReplyContext& ctx);

/// A successful answer's `result` object (an error answer gives its error object's fields).
[[nodiscard]] proto::Json result_json(const Answer& a, const ReplyContext& ctx);

/// The line to send for one reply of the control loop: the reply or error
/// (id echoed), or the event; nothing when the request had no id and succeeded.
[[nodiscard]] std::optional<proto::Json> encode_reply(const LoopReply& r, const ReplyContext& ctx);

}  // namespace obms

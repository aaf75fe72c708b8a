#include "obms/net/reply_encoder.hpp"

#include "common/overloaded.hpp"
#include "obms/learner.hpp"  // compass_reference_json

#include <cmath>
#include <utility>
#include <vector>

namespace obms {

namespace {

using proto::Json;

template <class T>
Json or_null(const std::optional<T>& v) {
  return v ? Json(*v) : Json(nullptr);
}

using common::Overloaded;

Json session_json(const store::SessionInfo& s) {
  Json end_t = s.end_t ? Json(common::to_seconds(*s.end_t)) : Json(nullptr);
  return Json{{"id", s.id},
              {"start_utc", s.start_utc},
              {"end_utc", or_null(s.end_utc)},
              {"start_t", common::to_seconds(s.start_t)},
              {"end_t", end_t},
              {"operator", s.operator_name},
              {"note", s.note},
              {"modes", s.modes_seen},
              {"samples", s.sample_count},
              {"learning_samples", s.learning_samples},
              {"first_tick", or_null(s.first_tick)},
              {"last_tick", or_null(s.last_tick)}};
}

Json session_list_json(const SessionListResult& r, std::size_t max_line_bytes) {
  // The reply must fit in one line of at most max_line_bytes (clients drop
  // longer ones, PROTOCOL.md section 1); 512 bytes are kept for the reply's
  // envelope (type, id, current, more, next_before). Newest first into the
  // budget; the oldest that do not fit are left for the next page (a
  // session object with a 1024-byte note of escapes can take several kB, so
  // the count alone cannot bound the line).
  const std::size_t budget = max_line_bytes > 1024 ? max_line_bytes - 512 : 512;
  std::vector<Json> kept;
  std::size_t bytes = 0;
  bool more = r.more;
  for (auto it = r.sessions.rbegin(); it != r.sessions.rend(); ++it) {
    Json j = session_json(*it);
    const std::size_t size = j.dump().size() + 1;  // and its comma
    if (bytes + size > budget && !kept.empty()) {  // one always goes, or paging would stall
      more = true;
      break;
    }
    bytes += size;
    kept.push_back(std::move(j));
  }
  Json list = Json::array();
  for (auto it = kept.rbegin(); it != kept.rend(); ++it) list.push_back(std::move(*it));
  const Json next_before = more && !list.empty() ? list.front()["id"] : Json();
  return Json{{"sessions", std::move(list)}, {"current", or_null(r.current)}, {"more", more}, {"next_before", next_before}};
}

Json episode_row_json(const store::EpisodeRow& e) {
  Json pose = nullptr;
  if (e.start_pose) {
    pose = Json{{"x", e.start_pose->x_m}, {"y", e.start_pose->y_m}, {"heading_deg", e.start_pose->heading_rad * 180.0 / M_PI}};
  }
  return Json{{"id", e.id},
              {"kind", e.kind},
              {"parent", or_null(e.parent_id)},
              {"operator", e.operator_name},
              {"start_utc", e.start_utc},
              {"end_utc", or_null(e.end_utc)},
              {"start_tick", e.start_tick},
              {"end_tick", or_null(e.end_tick)},
              {"start_t", common::to_seconds(e.start_t)},
              {"end_t", e.end_t ? Json(common::to_seconds(*e.end_t)) : Json(nullptr)},
              {"start_pose", std::move(pose)},
              {"units_start", e.units_start},
              {"units_end", or_null(e.units_end)},
              {"outcome", e.outcome.empty() ? Json(nullptr) : Json(e.outcome)},
              {"reason", e.reason},
              {"note", e.note},
              {"discarded", e.discarded}};
}

Json episode_list_json(const EpisodeListResult& r, std::size_t max_line_bytes) {
  // One line of at most max_line_bytes, as session_list: the newest that
  // fit, and `more` when older ones were left out.
  const std::size_t budget = max_line_bytes > 1024 ? max_line_bytes - 512 : 512;
  std::vector<Json> kept;
  std::size_t bytes = 0;
  bool more = false;
  for (auto it = r.episodes.rbegin(); it != r.episodes.rend(); ++it) {
    Json j = episode_row_json(*it);
    const std::size_t size = j.dump().size() + 1;
    if (bytes + size > budget && !kept.empty()) {
      more = true;
      break;
    }
    bytes += size;
    kept.push_back(std::move(j));
  }
  Json list = Json::array();
  for (auto it = kept.rbegin(); it != kept.rend(); ++it) list.push_back(std::move(*it));
  return Json{{"session", r.session}, {"episodes", std::move(list)}, {"more", more}};
}

}  // namespace

ReplyContext reply_context_for(const Config& config) {
  return ReplyContext{config.learning.preset, compass_reference_json(config.learning), config.server.max_line_bytes};
}

Json teaching_json(const TeachingSettings& t, bool active) {
  return Json{{"perturb_turn", t.perturb_turn},
              {"perturb_tau_s", t.perturb_tau_s},
              {"perturb_max", t.perturb_max},
              {"perturb_max_default", t.perturb_max_default},
              {"perturb_seed", t.perturb_seed},
              {"max_wheel_speed_rad_s", t.scale_rad_s},
              {"sigma_rad_s", t.perturb_turn * t.scale_rad_s},
              {"bound_rad_s", t.perturb_max * t.scale_rad_s},
              {"enabled", t.perturb_turn > 0.0 && t.perturb_max > 0.0},
              {"active", active}};
}

Json store_status_json(const StoreStatus& s) {
  return Json{{"file", s.file},
              {"session", or_null(s.session)},
              {"writing_ok", s.writing_ok},
              {"error", or_null(s.error)},
              {"committed", s.committed},
              {"dropped", s.dropped},
              {"write_failed", s.write_failed}};
}

Json episode_json(const EpisodeRecord& e) {
  Json pose = nullptr;
  if (e.start_pose) {
    pose = Json{{"x", e.start_pose->x_m}, {"y", e.start_pose->y_m}, {"heading_deg", e.start_pose->heading_rad * 180.0 / M_PI}};
  }
  return Json{{"id", e.id},
              {"kind", to_string(e.kind)},
              {"parent", or_null(e.parent)},
              {"start_tick", e.start_tick},
              {"end_tick", or_null(e.end_tick)},
              {"start_pose", std::move(pose)},
              {"units_start", e.units_start},
              {"units_end", e.end_tick ? Json(e.units_end) : Json(nullptr)},
              {"outcome", e.outcome ? Json(to_string(*e.outcome)) : Json(nullptr)},
              {"reason", e.reason},
              {"note", e.note},
              {"discarded", e.discarded}};
}

Json episode_counts_json(const EpisodeCounts& c) {
  return Json{{"demonstrations", c.demonstrations}, {"discarded", c.discarded}, {"trials", c.trials},
              {"successes", c.successes},           {"takeovers", c.takeovers}, {"corrections", c.corrections},
              {"resets", c.resets}};
}

Json open_episode_json(const OpenEpisode& e) {
  if (e.id == 0) return nullptr;
  return Json{{"id", e.id},
              {"kind", to_string(e.kind)},
              {"parent", e.parent != 0 ? Json(e.parent) : Json(nullptr)},
              {"start_tick", e.start_tick}};
}

Json model_json(const ModelSummary& m, const ReplyContext& ctx) {
  return Json{{"units", m.units},
              {"inputs", m.inputs},
              {"outputs", 2},
              {"observations", m.observations},
              {"samples_used", m.samples_used},
              {"kept_samples", m.kept_samples},
              {"preset", ctx.preset},
              {"mirror", m.mirror},
              {"input_kind", m.input_kind},
              {"compass_reference", ctx.compass_reference},
              {"name", m.name.empty() ? Json(nullptr) : Json(m.name)}};
}

Json result_json(const Answer& a, const ReplyContext& ctx) {
  return std::visit(
      Overloaded{
          [](const ReplyError& e) { return Json{{"code", to_string(e.code)}, {"message", e.message}}; },
          [](const ModeResult& r) {
            Json j{{"mode", r.mode}};
            if (r.previous) j["previous"] = *r.previous;
            return j;
          },
          [](const LearningResult& r) {
            return Json{{"learning", r.learning}, {"teaching", teaching_json(r.teaching, r.perturbation_active)}};
          },
          [&](const ModelResult& r) { return model_json(r.model, ctx); },
          [](const ModelSavedResult& r) { return Json{{"path", r.path}, {"units", r.units}}; },
          [](const ConsolidatedResult& r) {
            return Json{{"units", r.units},           {"samples", r.samples}, {"rmse_before", r.rmse_before},
                        {"rmse_after", r.rmse_after}, {"width", r.width},     {"duration_ms", r.duration_ms}};
          },
          [](const LockstepResult& r) { return Json{{"enabled", r.enabled}, {"tick", r.tick}}; },
          [](const PoseResult& r) { return Json{{"x", r.x_m}, {"y", r.y_m}, {"heading_deg", r.heading_deg}}; },
          [](const NoiseResult& r) { return Json{{"scale", r.scale}}; },
          [](const SeedResult& r) { return Json{{"seed", r.seed}}; },
          [](const SessionStartedResult& r) { return Json{{"session", r.session}, {"ended", or_null(r.ended)}}; },
          [](const SessionStoppedResult& r) { return Json{{"session", r.session}}; },
          [&](const SessionListResult& r) { return session_list_json(r, ctx.max_line_bytes); },
          [](const ReplayStartedResult& r) {
            return Json{{"session", r.session}, {"rate", r.rate}, {"samples", r.samples}};
          },
          [](const ReplayStoppedResult& r) { return Json{{"session", r.session}, {"played", r.played}}; },
          [](const RetrainResult& r) {
            return Json{{"path", r.path},         {"model_id", r.model_id},         {"units", r.units},
                        {"observations", r.observations}, {"skipped", r.skipped}, {"trained_on", r.trained_on},
                        {"loaded", r.loaded}};
          },
          [&](const EpisodeListResult& r) { return episode_list_json(r, ctx.max_line_bytes); },
          [](const EpisodeResult& r) {
            return Json{{"episode", episode_json(r.episode)}, {"counts", episode_counts_json(r.counts)}};
          },
      },
      a);
}

std::optional<Json> encode_reply(const LoopReply& r, const ReplyContext& ctx) {
  if (const auto* event = std::get_if<proto::ServerEvent>(&r.body)) return proto::to_json(*event);
  const Answer& a = std::get<Answer>(r.body);
  if (const auto* e = std::get_if<ReplyError>(&a)) return proto::make_error(r.id, e->code, e->message);
  if (!r.id) return std::nullopt;  // no id and it worked: nothing to say
  return proto::make_reply(*r.id, result_json(a, ctx));
}

}  // namespace obms

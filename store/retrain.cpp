#include "store/retrain.hpp"

#include <array>
#include <algorithm>
#include <charconv>
#include <cmath>
#include <limits>
#include <optional>

#include "store/reader.hpp"

namespace store {

namespace {

// Index in "<prefix><i><suffix>", or -1.
int channel_index(std::string_view name, std::string_view prefix, std::string_view suffix) {
  if (name.size() <= prefix.size() + suffix.size() || name.substr(0, prefix.size()) != prefix ||
      name.substr(name.size() - suffix.size()) != suffix) {
    return -1;
  }
  const std::string_view digits = name.substr(prefix.size(), name.size() - prefix.size() - suffix.size());
  int i = -1;
  const auto r = std::from_chars(digits.data(), digits.data() + digits.size(), i);
  if (r.ec != std::errc{} || r.ptr != digits.data() + digits.size()) return -1;
  return i;
}

// A model event's action, "" when there is none or it is not a string
// (json::value would throw on another type).
std::string action_of(const nlohmann::json& detail) {
  if (!detail.is_object()) return {};
  const auto a = detail.find("action");
  return a != detail.end() && a->is_string() ? a->get<std::string>() : std::string();
}

bool has_channel(const learn::Normalization& n, std::string_view name) {
  for (const auto& ch : n.inputs()) {
    if (ch.name == name) return true;
  }
  return false;
}

// The learner document a session recorded, or none (empty, not JSON or
// not an object: sessions of older files, or of a daemon without a learner).
std::optional<nlohmann::json> learner_doc(const std::string& learner_json) {
  auto doc = nlohmann::json::parse(learner_json, nullptr, false);
  if (doc.is_discarded() || !doc.is_object() || doc.empty()) return std::nullopt;
  return doc;
}

common::Result<learn::Model> parse_learner(const nlohmann::json& doc, const std::string& where) {
  auto m = doc.is_string() ? learn::model_from_string(doc.get<std::string>()) : learn::model_from_json(doc);
  if (!m) return common::fail(m.error().code, where + ": " + m.error().message);
  return m;
}

// The network to continue from `recorded` under the request's parameters.
common::Result<learn::Ran> starting_network(const learn::Model& recorded, const RetrainRequest& request,
                                            const std::string& where) {
  if (!request.params) return recorded.network;
  if (auto v = request.params->validate(); !v) return std::move(v).error();
  if (request.fresh || recorded.network.units() == 0) {
    return learn::Ran(recorded.network.input_dim(), recorded.network.output_dim(), *request.params);
  }
  auto net = learn::Ran::from_state(*request.params, recorded.network.state());
  if (!net) {
    return common::fail(net.error().code, where + ": cannot continue the recorded network under the new parameters (" +
                                              net.error().message + "); retrain with --fresh");
  }
  return net;
}

}  // namespace

std::size_t physical_inputs_by_name(const learn::Normalization& normalization, const hal::SensorFrame& frame,
                                    std::span<double> out, double compass_reference_deg) noexcept {
  const auto& inputs = normalization.inputs();
  if (inputs.size() > out.size()) return 0;
  for (std::size_t c = 0; c < inputs.size(); ++c) {
    const std::string_view name = inputs[c].name;
    if (name == "compass_deg") {
      out[c] = frame.compass_heading_deg;
    } else if (name == "compass_from_start_deg") {
      // As obms::physical_inputs: the normalisation wraps the difference.
      out[c] = frame.compass_heading_deg - compass_reference_deg;
    } else if (name == "caster_deg") {
      out[c] = frame.caster_angle_deg;
    } else if (const int s = channel_index(name, "sonar_", "_m"); s >= 0) {
      if (static_cast<std::size_t>(s) >= frame.sonar_count) return 0;
      out[c] = frame.sonar_range_m[static_cast<std::size_t>(s)];
    } else if (const int e = channel_index(name, "extra_", ""); e >= 0) {
      if (static_cast<std::size_t>(e) >= frame.extra_count) return 0;
      out[c] = frame.extra[static_cast<std::size_t>(e)];
    } else {
      return 0;
    }
  }
  return inputs.size();
}

common::Result<RetrainResult> retrain(const std::string& path, const RetrainRequest& request) {
  if (request.sessions.empty()) return common::fail("no_session", "retrain needs at least one session");
  auto reader = Reader::open(path);
  if (!reader) return std::move(reader).error();

  std::optional<learn::Model> model;
  std::uint64_t observations = 0;
  std::uint64_t skipped = 0;
  std::uint64_t resets = 0;
  std::uint64_t consolidated = 0;
  std::vector<double> phys;
  std::vector<double> x;
  std::array<double, 2> y{};
  for (const SessionId id : request.sessions) {
    const std::string where = path + ": session " + std::to_string(id);
    auto info = reader->session(id);
    if (!info) return std::move(info).error();
    if (!model) {
      const auto doc = learner_doc(info->learner_json);
      if (!doc) {
        return common::fail("no_learner", where + ": no learner was recorded with it (learner_json is \"" +
                                              info->learner_json.substr(0, 40) + "\"), so it cannot be retrained");
      }
      auto recorded = parse_learner(*doc, where + ": learner_json");
      if (!recorded) return std::move(recorded).error();
      auto net = starting_network(*recorded, request, where);
      if (!net) return std::move(net).error();
      model = learn::Model{std::move(net).value(), recorded->normalization, nlohmann::json::object(),
                           recorded->mirror};
      for (const auto& ch : model->normalization.inputs()) {
        hal::SensorFrame probe;
        probe.sonar_count = hal::kMaxSonars;
        probe.extra_count = hal::kMaxExtraSensors;
        learn::Normalization one;
        (void)one.add_input(ch);
        std::array<double, 1> v{};
        if (physical_inputs_by_name(one, probe, v) == 0) {
          return common::fail("bad_channel", where + ": learner input \"" + ch.name + "\" is not a recorded sensor");
        }
      }
      if (model->normalization.output_dim() != 2) {
        return common::fail("bad_model", where + ": the learner has " +
                                             std::to_string(model->normalization.output_dim()) +
                                             " outputs; retrain trains the two wheel speeds");
      }
      phys.resize(model->normalization.physical_input_dim());
      x.resize(model->normalization.network_input_dim());
    } else {
      // Samples are encoded by the first session's inputs: a later session
      // recorded with other inputs (another compass reference, say) would
      // be trained on readings that mean something else.
      if (const auto doc = learner_doc(info->learner_json)) {
        auto recorded = parse_learner(*doc, where + ": learner_json");
        if (!recorded) return std::move(recorded).error();
        if (!(recorded->normalization == model->normalization)) {
          return common::fail("bad_model", where + ": recorded with other learner inputs than session " +
                                               std::to_string(request.sessions.front()) +
                                               " (check [learning] inputs, compass_encoding, compass_reference and "
                                               "the sonar ranges); retrain them separately");
        }
      }
    }
    // Network replacements recorded during the session, in tick order.
    auto events = reader->events(id);
    if (!events) return std::move(events).error();
    std::vector<std::pair<std::uint64_t, learn::Model>> replacements;
    std::vector<std::uint64_t> consolidations;
    std::vector<std::pair<std::uint64_t, double>> references;
    for (const EventRow& e : *events) {
      if (e.kind != "model" || !e.tick) continue;
      const auto detail = nlohmann::json::parse(e.detail_json, nullptr, false);
      const std::string action = action_of(detail);
      if (action == "consolidate") {
        consolidations.push_back(*e.tick);
        continue;
      }
      if (action == "compass_reference") {
        const auto h = detail.find("heading_deg");
        if (h == detail.end() || !h->is_number() || !std::isfinite(h->get<double>())) {
          return common::fail("bad_event", where + ": event " + std::to_string(e.id) +
                                               ": a compass_reference without a finite heading_deg");
        }
        references.emplace_back(*e.tick, h->get<double>());
        continue;
      }
      if (!detail.is_object() || !detail.contains("learner")) continue;
      auto m = parse_learner(detail["learner"], where + ": event " + std::to_string(e.id));
      if (!m) return std::move(m).error();
      replacements.emplace_back(*e.tick, std::move(m).value());
    }
    std::stable_sort(replacements.begin(), replacements.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::sort(consolidations.begin(), consolidations.end());
    std::stable_sort(references.begin(), references.end(),
                     [](const auto& a, const auto& b) { return a.first < b.first; });
    std::size_t next_replacement = 0;
    std::size_t next_consolidation = 0;
    std::size_t next_reference = 0;
    double reference_deg = 0.0;
    bool reference_known = false;
    const bool from_start = has_channel(model->normalization, "compass_from_start_deg");
    auto apply_until = [&](std::uint64_t tick) -> common::Result<void> {
      while (next_reference < references.size() && references[next_reference].first <= tick) {
        reference_deg = references[next_reference++].second;
        reference_known = true;
      }
      while (next_consolidation < consolidations.size() && consolidations[next_consolidation] <= tick) {
        ++next_consolidation;
        // A network that keeps no samples (other parameters) has nothing to refit.
        if (model->network.params().keep_samples > 0 && model->network.kept_samples() > 0) {
          if (auto c = model->network.consolidate(); !c) return std::move(c).error();
          ++consolidated;
        }
      }
      while (next_replacement < replacements.size() && replacements[next_replacement].first <= tick) {
        auto net = starting_network(replacements[next_replacement].second, request, where);
        if (!net) return std::move(net).error();
        model->network = std::move(net).value();
        // A load replaced the whole model online, its mirror map included.
        model->mirror = replacements[next_replacement].second.mirror;
        ++resets;
        ++next_replacement;
      }
      return {};
    };

    auto cursor = reader->samples(id, /*learning_only=*/true);
    if (!cursor) return std::move(cursor).error();
    COMMON_TRY(cursor->for_each([&](const Sample& s) -> common::Result<void> {
      COMMON_TRY(apply_until(s.tick));
      if (from_start && !reference_known) {
        // obms records a reference before any sample measured from one; a
        // session without (events lost, another writer) cannot be replayed.
        return common::fail("no_reference", where + ": the learning sample of tick " + std::to_string(s.tick) +
                                                " has no compass_reference event before it, so the heading its "
                                                "compass_from_start_deg input was measured from is unknown");
      }
      // What the online learner was taught (schema 5); a sample without it
      // (older files, whose learner learned the command as sent) falls back
      // to the operator's command.
      const std::optional<hal::WheelCommand>& taught = s.taught_cmd ? s.taught_cmd : s.operator_cmd;
      if (!taught ||
          physical_inputs_by_name(model->normalization, s.frame, phys, reference_deg) != phys.size() ||
          !model->normalization.encode_inputs(phys, x)) {
        ++skipped;
        return {};
      }
      const std::array<double, 2> target{taught->left_rad_s, taught->right_rad_s};
      if (!model->normalization.encode_outputs(target, y)) {
        ++skipped;
        return {};
      }
      (void)learn::train(*model, x, y);
      ++observations;
      return {};
    }));
    // Consolidations after the last learning sample of the session.
    if (auto r = apply_until(std::numeric_limits<std::uint64_t>::max()); !r) return std::move(r).error();
  }
  if (observations == 0) {
    // Writing the starting network back as "retrained" would pass an
    // untrained (or merely copied) network off as a result.
    std::string ids;
    for (const SessionId id : request.sessions) ids += (ids.empty() ? "" : ", ") + std::to_string(id);
    return common::fail("no_samples", path + ": session(s) " + ids + " hold no sample with learning on that can be trained (" +
                                          std::to_string(skipped) + " skipped): nothing to retrain");
  }
  if (request.consolidate) {
    if (auto c = model->network.consolidate(); !c) return std::move(c).error();
    ++consolidated;
  }
  model->meta = {{"retrained_from", path},
                 {"sessions", request.sessions},
                 {"observations", observations},
                 {"params", request.params ? "override" : "recorded"}};
  return RetrainResult{std::move(*model), observations, skipped, resets, consolidated};
}

}  // namespace store

// Model files (learn/README.md): versioned JSON with base64 doubles, written
// atomically. Over 500 lines because the encoder, the strict decoder (one
// clear error per kind of bad file) and the reading of version 1 files must agree
// field by field, and are checked against each other in one place.

#include "learn/model.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <bit>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <fstream>
#include <sstream>

namespace learn {

namespace {

using common::fail;
using nlohmann::json;

static_assert(std::endian::native == std::endian::little, "model arrays are little-endian doubles");

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

std::string base64_encode(const unsigned char* data, std::size_t size) {
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 3 <= size; i += 3) {
    const unsigned v = (unsigned{data[i]} << 16) | (unsigned{data[i + 1]} << 8) | unsigned{data[i + 2]};
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (size - i == 1) {
    const unsigned v = unsigned{data[i]} << 16;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += "==";
  } else if (size - i == 2) {
    const unsigned v = (unsigned{data[i]} << 16) | (unsigned{data[i + 1]} << 8);
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += '=';
  }
  return out;
}

// Strict decoder: length a multiple of 4, padding only at the end.
bool base64_decode(std::string_view text, std::vector<unsigned char>& out) {
  if (text.size() % 4 != 0) return false;
  std::array<int, 256> value{};
  value.fill(-1);
  for (int i = 0; i < 64; ++i) value[static_cast<unsigned char>(kAlphabet[i])] = i;
  out.clear();
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    int v[4];
    int pad = 0;
    for (int q = 0; q < 4; ++q) {
      const char ch = text[i + static_cast<std::size_t>(q)];
      if (ch == '=') {
        if (i + 4 != text.size() || q < 2) return false;
        v[q] = 0;
        ++pad;
      } else {
        if (pad != 0) return false;
        v[q] = value[static_cast<unsigned char>(ch)];
        if (v[q] < 0) return false;
      }
    }
    const unsigned bits = (unsigned(v[0]) << 18) | (unsigned(v[1]) << 12) | (unsigned(v[2]) << 6) | unsigned(v[3]);
    out.push_back(static_cast<unsigned char>(bits >> 16));
    if (pad < 2) out.push_back(static_cast<unsigned char>((bits >> 8) & 255));
    if (pad < 1) out.push_back(static_cast<unsigned char>(bits & 255));
  }
  return true;
}

json encode_doubles(const std::vector<double>& v) {
  return base64_encode(reinterpret_cast<const unsigned char*>(v.data()), v.size() * sizeof(double));
}

// Error in a field, the path is prefixed by load_model.
common::Error field_error(std::string_view field, std::string_view what) {
  return fail("bad_model", "field '" + std::string(field) + "': " + std::string(what));
}

common::Result<const json*> member(const json& obj, std::string_view name, std::string_view where = {}) {
  const std::string full = where.empty() ? std::string(name) : std::string(where) + "." + std::string(name);
  if (!obj.is_object()) return field_error(where.empty() ? "(document)" : where, "not an object");
  auto it = obj.find(name);
  if (it == obj.end()) return field_error(full, "missing");
  return &*it;
}

common::Result<double> get_double(const json& obj, std::string_view name, std::string_view where = {}) {
  auto m = member(obj, name, where);
  if (!m) return m.error();
  const std::string full = where.empty() ? std::string(name) : std::string(where) + "." + std::string(name);
  if (!(*m)->is_number()) return field_error(full, "not a number");
  const double v = (*m)->get<double>();
  if (!std::isfinite(v)) return field_error(full, "not finite");
  return v;
}

common::Result<std::uint64_t> get_uint(const json& obj, std::string_view name, std::string_view where = {}) {
  auto m = member(obj, name, where);
  if (!m) return m.error();
  const std::string full = where.empty() ? std::string(name) : std::string(where) + "." + std::string(name);
  // In memory a signed integer may hold a count; from text, counts parse unsigned.
  if ((*m)->is_number_unsigned()) return (*m)->get<std::uint64_t>();
  if ((*m)->is_number_integer() && (*m)->get<std::int64_t>() >= 0) {
    return static_cast<std::uint64_t>((*m)->get<std::int64_t>());
  }
  return field_error(full, "not a non-negative integer");
}

common::Result<std::string> get_string(const json& obj, std::string_view name, std::string_view where = {}) {
  auto m = member(obj, name, where);
  if (!m) return m.error();
  const std::string full = where.empty() ? std::string(name) : std::string(where) + "." + std::string(name);
  if (!(*m)->is_string()) return field_error(full, "not a string");
  return (*m)->get<std::string>();
}

common::Result<bool> get_bool(const json& obj, std::string_view name, std::string_view where = {}) {
  auto m = member(obj, name, where);
  if (!m) return m.error();
  const std::string full = where.empty() ? std::string(name) : std::string(where) + "." + std::string(name);
  if (!(*m)->is_boolean()) return field_error(full, "not a boolean");
  return (*m)->get<bool>();
}

// A base64 array of exactly `count` doubles (finiteness is checked by Ran::from_state).
common::Result<std::vector<double>> get_doubles(const json& obj, std::string_view name, std::size_t count) {
  auto s = get_string(obj, name);
  if (!s) return s.error();
  std::vector<unsigned char> bytes;
  if (!base64_decode(*s, bytes)) return field_error(name, "not valid base64");
  if (bytes.size() != count * sizeof(double)) {
    return field_error(name, "holds " + std::to_string(bytes.size()) + " bytes, expected " +
                                 std::to_string(count * sizeof(double)) + " (" + std::to_string(count) +
                                 " doubles)");
  }
  std::vector<double> v(count);
  if (count != 0) std::memcpy(v.data(), bytes.data(), bytes.size());
  for (std::size_t i = 0; i < count; ++i) {
    if (!std::isfinite(v[i])) return field_error(name, "element " + std::to_string(i) + " is not finite");
  }
  return v;
}

json params_to_json(const RanParams& p) {
  return json{{"eps_min", p.eps_min},
              {"eps_max", p.eps_max},
              {"gamma", p.gamma},
              {"eta", p.eta},
              {"kd", p.kd},
              {"e_min", p.e_min},
              {"criterion", std::string(to_string(p.criterion))},
              {"update", std::string(to_string(p.update))},
              {"prune", p.prune},
              {"prune_threshold", p.prune_threshold},
              {"prune_window", p.prune_window},
              {"ekf_r", p.ekf_r},
              {"ekf_p0", p.ekf_p0},
              {"ekf_q", p.ekf_q},
              {"allocation", std::string(to_string(p.allocation))},
              {"width_rule", std::string(to_string(p.width_rule))},
              {"width", p.width},
              {"metric", std::string(to_string(p.metric))},
              {"metric_floor", p.metric_floor},
              {"metric_prior_n", p.metric_prior_n},
              {"adapt_centres", p.adapt_centres},
              {"linear", p.linear},
              {"select_distance", p.select_distance},
              {"select_error", p.select_error},
              {"keep_samples", p.keep_samples},
              {"ridge_lambda", p.ridge_lambda},
              {"refit_width", p.refit_width}};
}

// Version 2 added the teach options; a version 1 file has none of them and
// reads as those options switched off (their defaults).
common::Result<void> teach_params_from_json(const json& pj, RanParams& p) {
  const std::pair<const char*, double*> numbers[] = {
      {"width", &p.width},
      {"metric_floor", &p.metric_floor},
      {"metric_prior_n", &p.metric_prior_n},
      {"select_distance", &p.select_distance},
      {"select_error", &p.select_error},
      {"ridge_lambda", &p.ridge_lambda}};
  for (const auto& [name, dst] : numbers) {
    auto v = get_double(pj, name, "params");
    if (!v) return v.error();
    *dst = *v;
  }
  const std::pair<const char*, bool*> flags[] = {
      {"adapt_centres", &p.adapt_centres}, {"linear", &p.linear}, {"refit_width", &p.refit_width}};
  for (const auto& [name, dst] : flags) {
    auto v = get_bool(pj, name, "params");
    if (!v) return v.error();
    *dst = *v;
  }
  auto keep = get_uint(pj, "keep_samples", "params");
  if (!keep) return keep.error();
  if (*keep > 10000000ULL) return field_error("params.keep_samples", "out of range [0, 10000000]");
  p.keep_samples = static_cast<std::uint32_t>(*keep);
  auto alloc = get_string(pj, "allocation", "params");
  if (!alloc) return alloc.error();
  if (*alloc == "error_and_distance") p.allocation = Allocation::error_and_distance;
  else if (*alloc == "distance") p.allocation = Allocation::distance;
  else return field_error("params.allocation", "unknown value '" + *alloc + "' (error_and_distance or distance)");
  auto rule = get_string(pj, "width_rule", "params");
  if (!rule) return rule.error();
  if (*rule == "nearest") p.width_rule = WidthRule::nearest;
  else if (*rule == "shared") p.width_rule = WidthRule::shared;
  else return field_error("params.width_rule", "unknown value '" + *rule + "' (nearest or shared)");
  auto metric = get_string(pj, "metric", "params");
  if (!metric) return metric.error();
  if (*metric == "normalised") p.metric = Metric::normalised;
  else if (*metric == "input_std") p.metric = Metric::input_std;
  else return field_error("params.metric", "unknown value '" + *metric + "' (normalised or input_std)");
  return {};
}

common::Result<RanParams> params_from_json(const json& doc, std::uint64_t version) {
  auto pm = member(doc, "params");
  if (!pm) return pm.error();
  const json& pj = **pm;
  RanParams p;
  struct Field {
    const char* name;
    double* dst;
  };
  const Field fields[] = {{"eps_min", &p.eps_min}, {"eps_max", &p.eps_max}, {"gamma", &p.gamma},
                          {"eta", &p.eta},         {"kd", &p.kd},           {"e_min", &p.e_min},
                          {"prune_threshold", &p.prune_threshold},          {"ekf_r", &p.ekf_r},
                          {"ekf_p0", &p.ekf_p0},   {"ekf_q", &p.ekf_q}};
  for (const auto& f : fields) {
    auto v = get_double(pj, f.name, "params");
    if (!v) return v.error();
    *f.dst = *v;
  }
  auto crit = get_string(pj, "criterion", "params");
  if (!crit) return crit.error();
  if (*crit == "every_output") p.criterion = Criterion::every_output;
  else if (*crit == "error_norm") p.criterion = Criterion::error_norm;
  else return field_error("params.criterion", "unknown value '" + *crit + "' (every_output or error_norm)");
  auto upd = get_string(pj, "update", "params");
  if (!upd) return upd.error();
  if (*upd == "lms") p.update = Update::lms;
  else if (*upd == "ekf") p.update = Update::ekf;
  else return field_error("params.update", "unknown value '" + *upd + "' (lms or ekf)");
  auto prune = get_bool(pj, "prune", "params");
  if (!prune) return prune.error();
  p.prune = *prune;
  auto window = get_uint(pj, "prune_window", "params");
  if (!window) return window.error();
  if (*window < 1 || *window > 4294967295ULL) return field_error("params.prune_window", "out of range");
  p.prune_window = static_cast<std::uint32_t>(*window);
  if (version >= 2) {
    if (auto t = teach_params_from_json(pj, p); !t) return t.error();
  }
  if (auto ok = p.validate(); !ok) return field_error("params", ok.error().message);
  return p;
}

common::Result<Range> range_from(const json& obj, const std::string& where) {
  auto lo = get_double(obj, "min", where);
  if (!lo) return lo.error();
  auto hi = get_double(obj, "max", where);
  if (!hi) return hi.error();
  return Range{*lo, *hi};
}

json normalization_to_json(const Normalization& n) {
  json inputs = json::array();
  for (const auto& c : n.inputs()) {
    inputs.push_back(json{{"name", c.name}, {"encoding", std::string(to_string(c.encoding))},
                          {"min", c.range.min}, {"max", c.range.max}});
  }
  json outputs = json::array();
  for (const auto& c : n.outputs()) outputs.push_back(json{{"name", c.name}, {"min", c.range.min}, {"max", c.range.max}});
  return json{{"inputs", std::move(inputs)}, {"outputs", std::move(outputs)}};
}

common::Result<Normalization> normalization_from_json(const json& doc) {
  auto nm = member(doc, "normalization");
  if (!nm) return nm.error();
  const json& nj = **nm;
  Normalization n;
  for (const char* side : {"inputs", "outputs"}) {
    auto arr = member(nj, side, "normalization");
    if (!arr) return arr.error();
    const std::string where = std::string("normalization.") + side;
    if (!(*arr)->is_array()) return field_error(where, "not an array");
    std::size_t index = 0;
    for (const auto& c : **arr) {
      const std::string at = where + "[" + std::to_string(index++) + "]";
      auto name = get_string(c, "name", at);
      if (!name) return name.error();
      auto range = range_from(c, at);
      if (!range) return range.error();
      common::Result<void> added;
      if (std::string_view(side) == "inputs") {
        auto enc = get_string(c, "encoding", at);
        if (!enc) return enc.error();
        Encoding e = Encoding::linear;
        if (*enc == "linear") e = Encoding::linear;
        else if (*enc == "angle_raw") e = Encoding::angle_raw;
        else if (*enc == "angle_sincos") e = Encoding::angle_sincos;
        else return field_error(at + ".encoding", "unknown value '" + *enc + "'");
        added = n.add_input({*name, e, *range});
      } else {
        added = n.add_output({*name, *range});
      }
      if (!added) return field_error(at, added.error().message);
    }
  }
  return n;
}

}  // namespace

void set_provenance(Model& model, const ModelProvenance& p) {
  model.meta = nlohmann::json{{"saved_by", p.saved_by}, {"inputs", p.inputs}, {"tick", p.tick}};
  if (p.world) model.meta["world"] = *p.world;
}

common::Result<void> validate_mirror(const Mirror& mirror, std::size_t inputs, std::size_t outputs) {
  if (mirror.inputs.empty() && mirror.outputs.empty()) {
    if (!mirror.negate_inputs.empty()) return field_error("mirror.negate_inputs", "given without mirror.inputs");
    return {};
  }
  auto check = [](const std::vector<std::uint32_t>& map, std::size_t n, const char* what) -> common::Result<void> {
    if (map.size() != n) {
      return field_error(std::string("mirror.") + what,
                         "has " + std::to_string(map.size()) + " entries, expected " + std::to_string(n));
    }
    if (n > 64) return field_error(std::string("mirror.") + what, "more than 64 channels cannot be mirrored");
    for (std::size_t i = 0; i < n; ++i) {
      if (map[i] >= n || map[map[i]] != i) {
        return field_error(std::string("mirror.") + what, "is not a permutation that is its own inverse (entry " +
                                                             std::to_string(i) + ")");
      }
    }
    return {};
  };
  if (auto r = check(mirror.inputs, inputs, "inputs"); !r) return r;
  if (auto r = check(mirror.outputs, outputs, "outputs"); !r) return r;
  for (std::size_t k = 0; k < mirror.negate_inputs.size(); ++k) {
    const std::uint32_t i = mirror.negate_inputs[k];
    if (i >= inputs) {
      return field_error("mirror.negate_inputs", "entry " + std::to_string(k) + " (" + std::to_string(i) +
                                                      ") is not a network input (" + std::to_string(inputs) +
                                                      " inputs)");
    }
    if (k > 0 && i <= mirror.negate_inputs[k - 1]) {
      return field_error("mirror.negate_inputs", "entries must be strictly increasing (entry " + std::to_string(k) + ")");
    }
    // A negated input that the permutation also moved would not come back
    // when mirrored twice (x_i -> -x_j -> ...).
    if (mirror.inputs[i] != i) {
      return field_error("mirror.negate_inputs", "input " + std::to_string(i) + " is also moved by mirror.inputs");
    }
  }
  return {};
}

StepInfo train(Model& model, std::span<const double> x, std::span<const double> y,
               std::span<double> prediction) noexcept {
  StepInfo info = model.network.learn(x, y, prediction);
  const Mirror& m = model.mirror;
  // The mirrored copy belongs to the same demonstration: it trains when the
  // observation did, and the selection gate keeps judging the observations
  // against each other (not against the last mirrored copy, which would let
  // every repeat through).
  if (!m.enabled() || info.rejected || !info.selected || x.size() > 64 || y.size() > 64) return info;
  std::array<double, 64> mx{};
  std::array<double, 64> my{};
  // Loaded and built mirrors are validated (validate_mirror); this guard
  // keeps an unchecked one from reading or writing out of range.
  if (m.inputs.size() != x.size() || m.outputs.size() != y.size()) return info;
  for (std::size_t i = 0; i < x.size(); ++i) mx[i] = m.inputs[i] < x.size() ? x[m.inputs[i]] : 0.0;
  for (const std::uint32_t i : m.negate_inputs) {
    if (i < x.size()) mx[i] = -mx[i];
  }
  for (std::size_t j = 0; j < y.size(); ++j) my[j] = m.outputs[j] < y.size() ? y[m.outputs[j]] : 0.0;
  const StepInfo mirrored = model.network.learn_companion(std::span<const double>(mx.data(), x.size()),
                                                          std::span<const double>(my.data(), y.size()));
  info.allocated = info.allocated || mirrored.allocated;
  info.pruned += mirrored.pruned;
  info.selected = info.selected || mirrored.selected;
  info.units = mirrored.units;
  return info;
}

common::Result<nlohmann::json> model_to_json(const Model& model) {
  const Ran& net = model.network;
  if (model.normalization.network_input_dim() != net.input_dim() ||
      model.normalization.output_dim() != net.output_dim()) {
    return fail("bad_model", "normalisation has " + std::to_string(model.normalization.network_input_dim()) +
                                 " network inputs and " + std::to_string(model.normalization.output_dim()) +
                                 " outputs, network has " + std::to_string(net.input_dim()) + " and " +
                                 std::to_string(net.output_dim()));
  }
  // Never write a file that would not load again.
  if (auto r = validate_mirror(model.mirror, net.input_dim(), net.output_dim()); !r) return r.error();
  const RanState s = net.state();
  json doc{{"format", std::string(kModelFormat)},
           // Version 3 only when the file carries the signs (see kModelVersion).
           {"version", model.mirror.enabled() && !model.mirror.negate_inputs.empty() ? kModelVersion
                                                                                    : kModelVersionWithoutSigns},
           {"algorithm", "ran"},
           {"params", params_to_json(net.params())},
           {"input_dim", s.input_dim},
           {"output_dim", s.output_dim},
           {"units", net.units()},
           {"observations", s.observations},
           {"normalization", normalization_to_json(model.normalization)},
           {"centres", encode_doubles(s.centres)},
           {"widths", encode_doubles(s.widths)},
           {"weights", encode_doubles(s.weights)},
           {"bias", encode_doubles(s.bias)},
           {"meta", model.meta.is_null() ? json::object() : model.meta}};
  if (net.params().prune) doc["prune_counters"] = s.prune_counters;
  if (net.params().update == Update::ekf) doc["covariance"] = encode_doubles(s.covariance);
  doc["selected"] = s.selected;
  if (net.params().linear) doc["linear"] = encode_doubles(s.linear);
  if (!s.last_selected.empty()) doc["last_selected"] = encode_doubles(s.last_selected);
  if (net.params().metric == Metric::input_std) {
    doc["input_mean"] = encode_doubles(s.input_mean);
    doc["input_m2"] = encode_doubles(s.input_m2);
  }
  if (model.mirror.enabled()) {
    doc["mirror"] = json{{"inputs", model.mirror.inputs}, {"outputs", model.mirror.outputs}};
    // Written only when used, so a sonar-only mirror's file is as before.
    if (!model.mirror.negate_inputs.empty()) doc["mirror"]["negate_inputs"] = model.mirror.negate_inputs;
  }
  if (net.params().keep_samples > 0) {
    doc["kept_samples"] = s.samples.size() / (s.input_dim + s.output_dim);
    doc["samples"] = encode_doubles(s.samples);
  }
  return doc;
}

common::Result<Model> model_from_json(const nlohmann::json& doc) {
  if (!doc.is_object()) return fail("bad_model", "not a JSON object");
  auto format = get_string(doc, "format");
  if (!format) return format.error();
  if (*format != kModelFormat) return field_error("format", "is '" + *format + "', expected '" + std::string(kModelFormat) + "'");
  auto version = get_uint(doc, "version");
  if (!version) return version.error();
  if (*version < 1 || *version > static_cast<std::uint64_t>(kModelVersion)) {
    return fail("bad_version", "model version " + std::to_string(*version) +
                                   " is not supported (this build reads versions 1 to " +
                                   std::to_string(kModelVersion) + ")");
  }
  auto algorithm = get_string(doc, "algorithm");
  if (!algorithm) return algorithm.error();
  if (*algorithm != "ran") return field_error("algorithm", "is '" + *algorithm + "', expected 'ran'");
  auto params = params_from_json(doc, *version);
  if (!params) return params.error();
  auto d = get_uint(doc, "input_dim");
  if (!d) return d.error();
  auto k = get_uint(doc, "output_dim");
  if (!k) return k.error();
  auto m = get_uint(doc, "units");
  if (!m) return m.error();
  auto n = get_uint(doc, "observations");
  if (!n) return n.error();
  constexpr std::uint64_t kMaxDim = 1u << 16;
  constexpr std::uint64_t kMaxUnits = 1u << 24;
  if (*d < 1 || *d > kMaxDim) return field_error("input_dim", "out of range [1, 65536]");
  if (*k < 1 || *k > kMaxDim) return field_error("output_dim", "out of range [1, 65536]");
  if (*m > kMaxUnits || *m * (*d + *k) > (std::uint64_t{1} << 28)) return field_error("units", "too many units");
  auto norm = normalization_from_json(doc);
  if (!norm) return norm.error();
  if (norm->network_input_dim() != *d) {
    return field_error("normalization.inputs", "encode to " + std::to_string(norm->network_input_dim()) +
                                                   " network inputs, input_dim is " + std::to_string(*d));
  }
  if (norm->output_dim() != *k) {
    return field_error("normalization.outputs", "has " + std::to_string(norm->output_dim()) +
                                                    " channels, output_dim is " + std::to_string(*k));
  }
  RanState s;
  s.input_dim = static_cast<std::size_t>(*d);
  s.output_dim = static_cast<std::size_t>(*k);
  s.observations = *n;
  const auto mm = static_cast<std::size_t>(*m);
  auto centres = get_doubles(doc, "centres", mm * s.input_dim);
  if (!centres) return centres.error();
  auto widths = get_doubles(doc, "widths", mm);
  if (!widths) return widths.error();
  auto weights = get_doubles(doc, "weights", mm * s.output_dim);
  if (!weights) return weights.error();
  auto bias = get_doubles(doc, "bias", s.output_dim);
  if (!bias) return bias.error();
  s.centres = std::move(*centres);
  s.widths = std::move(*widths);
  s.weights = std::move(*weights);
  s.bias = std::move(*bias);
  if (params->prune) {
    auto pc = member(doc, "prune_counters");
    if (!pc) return pc.error();
    if (!(*pc)->is_array() || (*pc)->size() != mm) return field_error("prune_counters", "must be an array of " + std::to_string(mm) + " integers");
    for (const auto& c : **pc) {
      if (!c.is_number_integer() || c.get<std::int64_t>() < 0 || c.get<std::int64_t>() > 4294967295LL) {
        return field_error("prune_counters", "elements must be non-negative 32-bit integers");
      }
      s.prune_counters.push_back(static_cast<std::uint32_t>(c.get<std::int64_t>()));
    }
  }
  if (params->update == Update::ekf) {
    const std::size_t p = s.output_dim + mm * (s.output_dim + s.input_dim);
    if (p > 100000) return field_error("covariance", "EKF network too large");
    auto cov = get_doubles(doc, "covariance", p * p);
    if (!cov) return cov.error();
    s.covariance = std::move(*cov);
  }
  if (*version >= 2) {
    auto sel = get_uint(doc, "selected");
    if (!sel) return sel.error();
    s.selected = *sel;
  } else {
    s.selected = s.observations;  // version 1: every observation trained
  }
  if (params->linear) {
    auto lin = get_doubles(doc, "linear", s.output_dim * s.input_dim);
    if (!lin) return lin.error();
    s.linear = std::move(*lin);
  }
  if (doc.contains("last_selected")) {
    auto ls = get_doubles(doc, "last_selected", s.input_dim);
    if (!ls) return ls.error();
    s.last_selected = std::move(*ls);
  }
  if (params->metric == Metric::input_std) {
    auto mean = get_doubles(doc, "input_mean", s.input_dim);
    if (!mean) return mean.error();
    auto m2 = get_doubles(doc, "input_m2", s.input_dim);
    if (!m2) return m2.error();
    s.input_mean = std::move(*mean);
    s.input_m2 = std::move(*m2);
  }
  if (params->keep_samples > 0) {
    auto count = get_uint(doc, "kept_samples");
    if (!count) return count.error();
    if (*count > params->keep_samples) return field_error("kept_samples", "exceeds params.keep_samples");
    auto samples = get_doubles(doc, "samples", static_cast<std::size_t>(*count) * (s.input_dim + s.output_dim));
    if (!samples) return samples.error();
    s.samples = std::move(*samples);
  }
  auto net = Ran::from_state(*params, std::move(s));
  if (!net) return net.error();
  json meta = json::object();
  if (auto it = doc.find("meta"); it != doc.end()) {
    if (!it->is_object()) return field_error("meta", "not an object");
    meta = *it;
  }
  Mirror mirror;
  if (auto it = doc.find("mirror"); it != doc.end()) {
    for (const char* side : {"inputs", "outputs", "negate_inputs"}) {
      const bool optional = std::string_view(side) == "negate_inputs";
      if (optional && it->is_object() && !it->contains(side)) continue;
      if (optional && *version < 3) return field_error("mirror.negate_inputs", "needs a version 3 file");
      auto arr = member(*it, side, "mirror");
      if (!arr) return arr.error();
      if (!(*arr)->is_array()) return field_error(std::string("mirror.") + side, "not an array");
      auto& dst = optional ? mirror.negate_inputs
                           : (std::string_view(side) == "inputs" ? mirror.inputs : mirror.outputs);
      for (const auto& v : **arr) {
        if (!v.is_number_unsigned() || v.get<std::uint64_t>() > 65535) {
          return field_error(std::string("mirror.") + side, "entries must be channel indices");
        }
        dst.push_back(static_cast<std::uint32_t>(v.get<std::uint64_t>()));
      }
    }
    if (mirror.inputs.empty()) return field_error("mirror.inputs", "empty (omit mirror to switch it off)");
    if (auto r = validate_mirror(mirror, net->input_dim(), net->output_dim()); !r) return r.error();
  }
  return Model{std::move(*net), std::move(*norm), std::move(meta), std::move(mirror)};
}

common::Result<std::string> model_to_string(const Model& model) {
  auto doc = model_to_json(model);
  if (!doc) return doc.error();
  return doc->dump(1) + "\n";
}

common::Result<Model> model_from_string(std::string_view text) {
  json doc = json::parse(text.begin(), text.end(), nullptr, /*allow_exceptions=*/false);
  if (doc.is_discarded()) return fail("bad_model", "not valid JSON (truncated or corrupt)");
  return model_from_json(doc);
}

common::Result<Model> load_model(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return fail("io", path.string() + ": cannot open: " + std::strerror(errno));
  std::ostringstream buf;
  buf << in.rdbuf();
  if (in.bad()) return fail("io", path.string() + ": read error");
  auto model = model_from_string(buf.str());
  if (!model) {
    common::Error e = std::move(model).error();
    e.message = path.string() + ": " + e.message;
    return e;
  }
  return model;
}

namespace {

// RAII for a POSIX fd.
class Fd {
 public:
  explicit Fd(int fd) noexcept : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  ~Fd() { close(); }
  int get() const noexcept { return fd_; }
  int close() noexcept {
    int rc = 0;
    if (fd_ >= 0) rc = ::close(fd_);
    fd_ = -1;
    return rc;
  }

 private:
  int fd_;
};

common::Error io_error(const std::filesystem::path& p, const char* what) {
  return fail("io", p.string() + ": " + what + ": " + std::strerror(errno));
}

}  // namespace

common::Result<void> save_model(const Model& model, const std::filesystem::path& path) {
  auto text = model_to_string(model);
  if (!text) return text.error();
  const std::filesystem::path dir = path.has_parent_path() ? path.parent_path() : std::filesystem::path(".");
  std::string tmpl = (dir / ("." + path.filename().string() + ".tmp-XXXXXX")).string();
  Fd fd(::mkstemp(tmpl.data()));
  if (fd.get() < 0) return io_error(tmpl, "cannot create temporary file");
  const std::filesystem::path tmp = tmpl;
  auto give_up = [&](const char* what) {
    common::Error e = io_error(tmp, what);
    fd.close();
    ::unlink(tmp.c_str());
    return e;
  };
  const char* p = text->data();
  std::size_t left = text->size();
  while (left > 0) {
    const ssize_t w = ::write(fd.get(), p, left);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return give_up("write failed");
    p += w;
    left -= static_cast<std::size_t>(w);
  }
  if (::fchmod(fd.get(), 0644) != 0) return give_up("chmod failed");
  if (::fsync(fd.get()) != 0) return give_up("fsync failed");
  if (fd.close() != 0) {
    common::Error e = io_error(tmp, "close failed");
    ::unlink(tmp.c_str());
    return e;
  }
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    common::Error e = io_error(path, "rename failed");
    ::unlink(tmp.c_str());
    return e;
  }
  Fd dfd(::open(dir.c_str(), O_RDONLY | O_DIRECTORY));
  if (dfd.get() < 0 || ::fsync(dfd.get()) != 0) return io_error(dir, "fsync of directory failed");
  return {};
}

common::Result<std::vector<std::filesystem::path>> remove_stale_temporaries(const std::filesystem::path& dir,
                                                                         std::chrono::seconds min_age) {
  namespace fs = std::filesystem;
  std::vector<fs::path> removed;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return removed;
  const auto now = fs::file_time_type::clock::now();
  for (fs::directory_iterator it(dir, ec), end; !ec && it != end; it.increment(ec)) {
    const std::string name = it->path().filename().string();
    // save_model's template: "." + target name + ".tmp-" + six mkstemp characters.
    const auto mark = name.rfind(".tmp-");
    if (name.size() < 2 || name.front() != '.' || mark == std::string::npos || mark < 2 ||
        name.size() - mark != 11 || !it->is_regular_file(ec))
      continue;
    const auto mtime = fs::last_write_time(it->path(), ec);
    if (ec || now - mtime < min_age) continue;
    if (fs::remove(it->path(), ec)) removed.push_back(it->path());
  }
  if (ec) return fail("io", dir.string() + ": cannot list the model directory: " + ec.message());
  return removed;
}

}  // namespace learn

// ran: train, run and inspect resource-allocating RBF network models.
//   ran train --inputs D --outputs K [--preset paper|platt|teach] [--set NAME=VALUE ...]
//             [--model IN.json] DATA.csv -o OUT.json
//   ran predict MODEL.json DATA.csv [--physical]
//   ran info MODEL.json
// Training data are already in [-1, 1]; the model gets identity normalisation
// (or keeps the one of --model). See learn/README.md.

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include "common/version.hpp"
#include "learn/model.hpp"
#include "tools/ran/csv.hpp"

namespace {

using nlohmann::json;

int report(const common::Error& e) {
  std::cerr << "ran: error: " << e.message << " [" << e.code << "]\n";
  return 1;
}

struct TrainArgs {
  std::size_t inputs = 0;
  std::size_t outputs = 0;
  std::string preset = "paper";
  bool preset_given = false;
  std::vector<std::string> sets;
  std::string model_in;
  std::string data;
  std::string out;
};

int train(const TrainArgs& a) {
  std::optional<learn::Model> model;
  if (!a.model_in.empty()) {
    if (a.preset_given || !a.sets.empty()) {
      return report(common::fail("usage",
                                 "--preset/--set cannot be combined with --model: continued training keeps the "
                                 "stored parameters so it equals uninterrupted training"));
    }
    auto loaded = learn::load_model(a.model_in);
    if (!loaded) return report(loaded.error());
    if (loaded->network.input_dim() != a.inputs || loaded->network.output_dim() != a.outputs) {
      return report(common::fail("usage", a.model_in + " has " + std::to_string(loaded->network.input_dim()) +
                                              " inputs and " + std::to_string(loaded->network.output_dim()) +
                                              " outputs, but --inputs " + std::to_string(a.inputs) +
                                              " --outputs " + std::to_string(a.outputs) + " were given"));
    }
    model.emplace(std::move(*loaded));
  } else {
    auto base = learn::RanParams::preset(a.preset.empty() ? "paper" : a.preset);
    if (!base) return report(base.error());
    learn::RanParams params = *base;
    for (const auto& s : a.sets) {
      const auto eq = s.find('=');
      if (eq == std::string::npos || eq == 0) {
        return report(common::fail("usage", "--set '" + s + "': expected NAME=VALUE"));
      }
      auto ok = params.set(std::string_view(s).substr(0, eq), std::string_view(s).substr(eq + 1));
      if (!ok) return report(ok.error());
    }
    if (auto v = params.validate(); !v) return report(v.error());
    model.emplace(learn::Model{learn::Ran(a.inputs, a.outputs, params),
                               learn::Normalization::identity(a.inputs, a.outputs),
                               json{{"trained_by", "ran train"}}, {}});
  }

  auto table = ran_tool::read_csv(a.data, {a.inputs + a.outputs, 0, 0, true});
  if (!table) return report(table.error());

  learn::Ran& net = model->network;
  std::size_t allocated = 0;
  std::size_t pruned = 0;
  double sq_error = 0.0;
  std::vector<double> out(a.outputs);
  for (std::size_t r = 0; r < table->rows(); ++r) {
    const double* row = table->row(r);
    std::span<const double> x(row, a.inputs);
    std::span<const double> y(row + a.inputs, a.outputs);
    // Prequential error: the prediction before learning this observation.
    net.predict(x, out);
    for (std::size_t j = 0; j < a.outputs; ++j) sq_error += (y[j] - out[j]) * (y[j] - out[j]);
    const auto info = learn::train(*model, x, y);
    allocated += info.allocated ? 1 : 0;
    pruned += info.pruned;
  }
  if (auto ok = learn::save_model(*model, a.out); !ok) return report(ok.error());
  const double samples = static_cast<double>(table->rows());
  json summary{{"units", net.units()},
               {"samples", table->rows()},
               {"observations", net.observations()},
               {"allocated", allocated},
               {"pruned", pruned},
               {"online_rmse", table->rows() == 0 ? 0.0 : std::sqrt(sq_error / (samples * double(a.outputs)))},
               {"criterion", std::string(learn::to_string(net.params().criterion))},
               {"update", std::string(learn::to_string(net.params().update))},
               {"prune", net.params().prune},
               {"model", a.out}};
  std::cout << summary.dump() << "\n";
  return 0;
}

int predict(const std::string& model_path, const std::string& data, bool physical) {
  auto model = learn::load_model(model_path);
  if (!model) return report(model.error());
  const learn::Ran& net = model->network;
  const learn::Normalization& norm = model->normalization;
  const std::size_t d = physical ? norm.physical_input_dim() : net.input_dim();
  auto table = ran_tool::read_csv(data, {0, d, d, false});
  if (!table) return report(table.error());
  std::vector<double> x(net.input_dim());
  std::vector<double> y(net.output_dim());
  std::vector<double> phys(net.output_dim());
  std::string line;
  char buf[40];
  for (std::size_t r = 0; r < table->rows(); ++r) {
    const double* row = table->row(r);
    if (physical) {
      (void)norm.encode_inputs(std::span<const double>(row, d), x);  // CSV values are finite
      net.predict(x, y);
      (void)norm.decode_outputs(y, phys);
    } else {
      net.predict(std::span<const double>(row, d), y);
      phys = y;
    }
    line.clear();
    for (std::size_t j = 0; j < phys.size(); ++j) {
      std::snprintf(buf, sizeof buf, "%.17g", phys[j]);
      if (j != 0) line += ',';
      line += buf;
    }
    line += '\n';
    std::fwrite(line.data(), 1, line.size(), stdout);
  }
  return std::fflush(stdout) == 0 ? 0 : report(common::fail("io", "cannot write to stdout"));
}

int info(const std::string& model_path) {
  auto model = learn::load_model(model_path);
  if (!model) return report(model.error());
  auto doc = learn::model_to_json(*model);
  if (!doc) return report(doc.error());
  const learn::Ran& net = model->network;
  json summary{{"format", (*doc)["format"]},
               {"version", (*doc)["version"]},
               {"algorithm", (*doc)["algorithm"]},
               {"params", (*doc)["params"]},
               {"input_dim", net.input_dim()},
               {"output_dim", net.output_dim()},
               {"units", net.units()},
               {"observations", net.observations()},
               {"distance_threshold", net.distance_threshold(net.observations())},
               {"normalization", (*doc)["normalization"]},
               {"meta", model->meta}};
  json bias = json::array();
  for (double b : net.bias()) bias.push_back(b);
  summary["bias"] = bias;
  if (net.units() > 0) {
    double lo = INFINITY, hi = 0, sum = 0;
    for (double w : net.widths()) {
      lo = std::min(lo, w);
      hi = std::max(hi, w);
      sum += w;
    }
    summary["widths"] = json{{"min", lo}, {"max", hi}, {"mean", sum / double(net.units())}};
  }
  std::cout << summary.dump(2) << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"ran: the resource-allocating RBF network of the paper (see learn/README.md)"};
  app.set_version_flag("--version", common::version_line("ran"));
  app.require_subcommand(1);

  TrainArgs t;
  auto* train_cmd = app.add_subcommand("train", "train online, one pass over DATA.csv (rows: D inputs, K targets in [-1, 1])");
  train_cmd->add_option("--inputs", t.inputs, "D, input columns")->required()->check(CLI::Range(1, 65536));
  train_cmd->add_option("--outputs", t.outputs, "K, target columns")->required()->check(CLI::Range(1, 65536));
  train_cmd->add_option("--preset", t.preset, "parameter preset")->check(CLI::IsMember({"paper", "platt", "teach"}));
  train_cmd->add_option("--set", t.sets, "override a parameter: NAME=VALUE (repeatable)")->allow_extra_args(false);
  train_cmd->add_option("--model", t.model_in, "continue training this model")->check(CLI::ExistingFile);
  train_cmd->add_option("data", t.data, "DATA.csv")->required();
  train_cmd->add_option("-o,--output", t.out, "OUT.json, written atomically")->required();

  std::string model_path;
  std::string data;
  bool physical = false;
  auto* predict_cmd = app.add_subcommand("predict", "print K outputs per row (%.17g) for the first D columns of DATA.csv");
  predict_cmd->add_option("model", model_path, "MODEL.json")->required();
  predict_cmd->add_option("data", data, "DATA.csv")->required();
  predict_cmd->add_flag("--physical", physical, "rows are physical values: apply the model's normalisation");

  std::string info_path;
  auto* info_cmd = app.add_subcommand("info", "describe a model file");
  info_cmd->add_option("model", info_path, "MODEL.json")->required();

  CLI11_PARSE(app, argc, argv);
  try {
    if (train_cmd->parsed()) {
      t.preset_given = train_cmd->count("--preset") > 0;
      return train(t);
    }
    if (predict_cmd->parsed()) return predict(model_path, data, physical);
    return info(info_path);
  } catch (const std::exception& e) {
    std::cerr << "ran: error: " << e.what() << "\n";
    return 1;
  }
}

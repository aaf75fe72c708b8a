// Accuracy of the RAN variants on two benchmarks, one online pass each:
//  - Mackey-Glass t+85: dx/dt = a x(t-tau) / (1 + x(t-tau)^10) - b x(t),
//    a = 0.2, b = 0.1, tau = 17, integrated by RK4 with dt = 0.1 (delayed
//    values at half steps by linear interpolation of the stored history),
//    history x = 1.2 for t <= 0, the first 1000 time units discarded. Inputs
//    x(t), x(t-6), x(t-12), x(t-18), target x(t+85), sampled at integer t,
//    scaled linearly to [-1, 1] from the series' min and max. 3000 training
//    samples (t consecutive) in one pass, then 500 test samples (the next t).
//    NDEI = test RMSE / standard deviation of the test targets.
//  - UCI wall-following (SCITOS G5, 24 and 4 ultrasonic sensors): inputs
//    linear from [0, 5] m, outputs one-hot in [-1, 1] over the four classes,
//    online on the first three quarters of the file in order, tested on the
//    last quarter: accuracy (argmax) and units.
//   learn_accuracy [--data DIR] [--task all|mackey-glass|wallfollow] [--ekf] [--set NAME=VALUE ...]
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "common/version.hpp"
#include "learn/ran.hpp"

namespace {

struct Variant {
  std::string name;
  learn::RanParams params;
};

struct Result {
  std::string task;
  std::string variant;
  double score = 0;  // NDEI or accuracy
  std::size_t units = 0;
  std::size_t allocated = 0;
  std::size_t pruned = 0;
  double train_seconds = 0;
};

// ---- Mackey-Glass ------------------------------------------------------------

std::vector<double> mackey_glass(std::size_t time_units) {
  constexpr double a = 0.2, b = 0.1, tau = 17.0, dt = 0.1;
  constexpr std::size_t per_unit = 10;  // 1 / dt
  constexpr std::size_t lag = 170;      // tau / dt
  const std::size_t steps = time_units * per_unit;
  std::vector<double> x(steps + lag + 1, 1.2);  // x[lag] is t = 0
  auto f = [&](double now, double delayed) { return a * delayed / (1.0 + std::pow(delayed, 10.0)) - b * now; };
  for (std::size_t s = lag; s < lag + steps; ++s) {
    const double d0 = x[s - lag];
    const double d1 = x[s - lag + 1];
    const double dh = 0.5 * (d0 + d1);
    const double k1 = f(x[s], d0);
    const double k2 = f(x[s] + 0.5 * dt * k1, dh);
    const double k3 = f(x[s] + 0.5 * dt * k2, dh);
    const double k4 = f(x[s] + dt * k3, d1);
    x[s + 1] = x[s] + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4);
  }
  std::vector<double> at_integer_t(time_units + 1);
  for (std::size_t t = 0; t <= time_units; ++t) at_integer_t[t] = x[lag + t * per_unit];
  (void)tau;
  return at_integer_t;
}

Result run_mackey_glass(const Variant& v) {
  constexpr std::size_t kTransient = 1000, kTrain = 3000, kTest = 500, kHorizon = 85, kMaxLag = 18;
  const auto series = mackey_glass(kTransient + kMaxLag + kTrain + kTest + kHorizon + 1);
  const auto [lo_it, hi_it] = std::minmax_element(series.begin() + kTransient, series.end());
  const double lo = *lo_it, hi = *hi_it;
  auto scaled = [&](std::size_t t) { return 2.0 * (series[t] - lo) / (hi - lo) - 1.0; };
  auto sample = [&](std::size_t t, double* x, double* y) {
    x[0] = scaled(t);
    x[1] = scaled(t - 6);
    x[2] = scaled(t - 12);
    x[3] = scaled(t - 18);
    y[0] = scaled(t + kHorizon);
  };
  learn::Ran net(4, 1, v.params);
  Result r{"mackey-glass t+85", v.name};
  const std::size_t t0 = kTransient + kMaxLag;
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t t = t0; t < t0 + kTrain; ++t) {
    double x[4], y[1];
    sample(t, x, y);
    const auto info = net.learn(x, y);
    r.allocated += info.allocated ? 1 : 0;
    r.pruned += info.pruned;
  }
  r.train_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  double se = 0, sum = 0, sum2 = 0;
  for (std::size_t t = t0 + kTrain; t < t0 + kTrain + kTest; ++t) {
    double x[4], y[1], out[1];
    sample(t, x, y);
    net.predict(x, out);
    se += (y[0] - out[0]) * (y[0] - out[0]);
    sum += y[0];
    sum2 += y[0] * y[0];
  }
  const double n = kTest;
  const double var = sum2 / n - (sum / n) * (sum / n);
  r.score = std::sqrt(se / n) / std::sqrt(var);
  r.units = net.units();
  return r;
}

// ---- Wall-following ------------------------------------------------------------

struct WallData {
  std::vector<std::vector<double>> inputs;
  std::vector<std::size_t> labels;
  std::vector<std::string> classes;
};

common::Result<WallData> read_wall(const std::filesystem::path& file, std::size_t sensors) {
  std::ifstream in(file);
  if (!in) return common::fail("io", file.string() + ": cannot open");
  const std::vector<std::string> classes = {"Move-Forward", "Slight-Right-Turn", "Sharp-Right-Turn", "Slight-Left-Turn"};
  WallData d;
  d.classes = classes;
  std::string line;
  std::size_t line_no = 0;
  while (std::getline(in, line)) {
    ++line_no;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (line.empty()) continue;
    std::stringstream ss(line);
    std::string field;
    std::vector<std::string> fields;
    while (std::getline(ss, field, ',')) fields.push_back(field);
    const std::string where = file.string() + ":" + std::to_string(line_no) + ": ";
    if (fields.size() != sensors + 1) {
      return common::fail("bad_data", where + "expected " + std::to_string(sensors + 1) + " fields, got " +
                                          std::to_string(fields.size()));
    }
    std::vector<double> row(sensors);
    for (std::size_t i = 0; i < sensors; ++i) {
      char* end = nullptr;
      row[i] = std::strtod(fields[i].c_str(), &end);
      if (end == fields[i].c_str() || *end != '\0' || !std::isfinite(row[i])) {
        return common::fail("bad_data", where + "field " + std::to_string(i + 1) + " '" + fields[i] + "' is not a number");
      }
    }
    const auto it = std::find(classes.begin(), classes.end(), fields.back());
    if (it == classes.end()) return common::fail("bad_data", where + "unknown class '" + fields.back() + "'");
    d.inputs.push_back(std::move(row));
    d.labels.push_back(static_cast<std::size_t>(it - classes.begin()));
  }
  if (d.inputs.size() < 8) return common::fail("bad_data", file.string() + ": too few rows");
  return d;
}

Result run_wall(const WallData& d, std::size_t sensors, const Variant& v) {
  constexpr double kRangeMax_m = 5.0;  // sensor readings are 0.34..5.09 m; 5 m is the maximum range
  const std::size_t k = d.classes.size();
  const std::size_t train_rows = d.inputs.size() * 3 / 4;
  learn::Ran net(sensors, k, v.params);
  Result r{"wallfollow " + std::to_string(sensors) + " sensors", v.name};
  std::vector<double> x(sensors), y(k), out(k);
  auto encode = [&](std::size_t row) {
    for (std::size_t i = 0; i < sensors; ++i) {
      x[i] = std::clamp(2.0 * d.inputs[row][i] / kRangeMax_m - 1.0, -1.0, 1.0);
    }
    for (std::size_t j = 0; j < k; ++j) y[j] = j == d.labels[row] ? 1.0 : -1.0;
  };
  const auto start = std::chrono::steady_clock::now();
  for (std::size_t row = 0; row < train_rows; ++row) {
    encode(row);
    const auto info = net.learn(x, y);
    r.allocated += info.allocated ? 1 : 0;
    r.pruned += info.pruned;
  }
  r.train_seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::size_t correct = 0;
  for (std::size_t row = train_rows; row < d.inputs.size(); ++row) {
    encode(row);
    net.predict(x, out);
    const auto best = static_cast<std::size_t>(std::max_element(out.begin(), out.end()) - out.begin());
    correct += best == d.labels[row] ? 1 : 0;
  }
  r.score = static_cast<double>(correct) / static_cast<double>(d.inputs.size() - train_rows);
  r.units = net.units();
  return r;
}

// Context for the accuracies: always answer the training quarters' most frequent class.
Result majority_baseline(const WallData& d, std::size_t sensors) {
  const std::size_t train_rows = d.inputs.size() * 3 / 4;
  std::vector<std::size_t> count(d.classes.size(), 0);
  for (std::size_t row = 0; row < train_rows; ++row) ++count[d.labels[row]];
  const auto best = static_cast<std::size_t>(std::max_element(count.begin(), count.end()) - count.begin());
  std::size_t correct = 0;
  for (std::size_t row = train_rows; row < d.inputs.size(); ++row) correct += d.labels[row] == best ? 1 : 0;
  Result r{"wallfollow " + std::to_string(sensors) + " sensors", "majority-class"};
  r.score = static_cast<double>(correct) / static_cast<double>(d.inputs.size() - train_rows);
  return r;
}

std::filesystem::path default_data_dir() {
  // The repository's parent holds shared/ (CI clones beside it; /work/main -> /work/shared).
  return std::filesystem::path(OBMS_SOURCE_DIR).parent_path() / "shared" / "data" / "wallfollow";
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"learn_accuracy: NDEI on Mackey-Glass t+85 and accuracy on the wall-following data"};
  app.set_version_flag("--version", common::version_line("learn_accuracy"));
  std::string data_dir = default_data_dir().string();
  std::string task = "all";
  bool with_ekf = false;
  std::vector<std::string> sets;
  bool as_json = false;
  app.add_option("--data", data_dir, "folder with sensor_readings_{24,4}.data (default: " + data_dir + ")");
  app.add_option("--task", task, "which benchmark: all, mackey-glass or wallfollow");
  app.add_flag("--ekf", with_ekf, "also run the EKF update on Mackey-Glass (slow beyond ~100 units)");
  app.add_option("--set", sets, "override a parameter in every variant: NAME=VALUE")->allow_extra_args(false);
  app.add_flag("--json", as_json, "print the results as JSON lines");
  CLI11_PARSE(app, argc, argv);
  if (task != "all" && task != "mackey-glass" && task != "wallfollow") {
    std::cerr << "learn_accuracy: error: --task '" << task << "': expected all, mackey-glass or wallfollow\n";
    return 2;
  }

  // The presets and options as shipped, then the same with parameters in
  // the range Platt (1991) used for Mackey-Glass (larger resolution floor,
  // wider units, slow learning rate), to separate "criterion/option" from
  // "parameter values" effects.
  learn::RanParams p91 = learn::RanParams::paper();
  p91.eps_max = 0.7;
  p91.eps_min = 0.07;
  p91.e_min = 0.05;
  p91.kd = 0.87;
  p91.eta = 0.02;
  p91.gamma = 0.9429;  // exp(-1/17)
  auto with = [](learn::RanParams p, auto change) {
    change(p);
    return p;
  };
  std::vector<Variant> variants = {
      {"paper", learn::RanParams::paper()},
      {"platt", learn::RanParams::platt()},
      {"paper+prune", with(learn::RanParams::paper(), [](auto& p) { p.prune = true; })},
      {"platt+prune", with(learn::RanParams::platt(), [](auto& p) { p.prune = true; })},
      {"p91", p91},
      {"p91+platt", with(p91, [](auto& p) { p.criterion = learn::Criterion::error_norm; })},
      {"p91+prune", with(p91, [](auto& p) {
         p.prune = true;
         p.prune_window = 300;
       })},
      {"p91+platt+prune", with(p91, [](auto& p) {
         p.criterion = learn::Criterion::error_norm;
         p.prune = true;
         p.prune_window = 300;
       })},
  };
  if (with_ekf) {
    // The EKF covariance is (K + m(K+D))^2 doubles: only for small networks,
    // so the resolution floor is raised to keep m near 100.
    variants.push_back({"p91(eps_min=0.25)", with(p91, [](auto& p) { p.eps_min = 0.25; })});
    variants.push_back({"ekf(eps_min=0.25)", with(p91, [](auto& p) {
                          p.update = learn::Update::ekf;
                          p.eps_min = 0.25;
                          p.eps_max = 0.7;
                        })});
  }
  for (const auto& s : sets) {
    const auto eq = s.find('=');
    if (eq == std::string::npos) {
      std::cerr << "learn_accuracy: error: --set '" << s << "': expected NAME=VALUE\n";
      return 1;
    }
    for (auto& v : variants) {
      auto ok = v.params.set(std::string_view(s).substr(0, eq), std::string_view(s).substr(eq + 1));
      if (!ok) {
        std::cerr << "learn_accuracy: error: " << ok.error().message << "\n";
        return 1;
      }
    }
  }

  std::vector<Result> results;
  if (task == "all" || task == "mackey-glass") {
    const auto series = mackey_glass(5000);
    const auto [lo, hi] = std::minmax_element(series.begin() + 1000, series.end());
    if (!as_json) std::printf("mackey-glass (RK4, dt 0.1): x in [%.4f, %.4f] after t = 1000\n", *lo, *hi);
    for (const auto& v : variants) results.push_back(run_mackey_glass(v));
  }
  if (task == "all" || task == "wallfollow") {
    for (std::size_t sensors : {std::size_t{24}, std::size_t{4}}) {
      const auto file = std::filesystem::path(data_dir) / ("sensor_readings_" + std::to_string(sensors) + ".data");
      auto d = read_wall(file, sensors);
      if (!d) {
        std::cerr << "learn_accuracy: error: " << d.error().message << " (use --data DIR)\n";
        return 1;
      }
      results.push_back(majority_baseline(*d, sensors));
      for (const auto& v : variants) {
        // The EKF covariance grows as (K + m(K+D))^2: on 24 inputs with
        // thousands of units it would need gigabytes, so EKF is Mackey-Glass only.
        if (v.params.update == learn::Update::ekf) continue;
        results.push_back(run_wall(*d, sensors, v));
      }
    }
  }
  if (!as_json) {
    std::printf("%-24s %-18s %10s %7s %9s %7s %8s\n", "task", "variant", "score", "units", "allocated", "pruned",
                "train_s");
  }
  for (const auto& r : results) {
    if (as_json) {
      const bool mg = r.task.rfind("mackey", 0) == 0;
      std::cout << nlohmann::json{{"task", r.task}, {"variant", r.variant}, {mg ? "ndei" : "accuracy", r.score},
                                  {"units", r.units}, {"allocated", r.allocated}, {"pruned", r.pruned},
                                  {"train_seconds", r.train_seconds}}
                       .dump()
                << "\n";
    } else {
      std::printf("%-24s %-18s %10.4f %7zu %9zu %7zu %8.2f\n", r.task.c_str(), r.variant.c_str(), r.score, r.units,
                  r.allocated, r.pruned, r.train_seconds);
    }
  }
  if (!as_json) std::printf("score: NDEI for mackey-glass (lower is better), test accuracy for wallfollow\n");
  return 0;
}

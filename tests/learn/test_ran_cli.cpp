// The ran command end to end: the real binary on real files.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <sys/wait.h>
#include <unistd.h>

#include <nlohmann/json.hpp>

#include "learn/model.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;

struct CliRun {
  int status = -1;
  std::string out;  // stdout and stderr together
};

CliRun run(const std::string& args) {
  const std::string cmd = std::string(OBMS_BINARY_DIR) + "/bin/ran " + args + " 2>&1";
  CliRun r;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int st = ::pclose(p);
  r.status = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  return r;
}

class RanCli : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937 rng(2);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int i = 0; i < 400; ++i) {
      const double a = u(rng), b = u(rng);
      rows_.push_back({a, b, 0.8 * std::sin(2 * a), 0.5 * std::cos(a * b)});
    }
    write("all.csv", 0, 400);
    write("first.csv", 0, 170);
    write("second.csv", 170, 400);
  }

  void write(const char* name, std::size_t from, std::size_t to) {
    std::ofstream f(dir_ / name);
    char buf[128];
    for (std::size_t i = from; i < to; ++i) {
      std::snprintf(buf, sizeof buf, "%.17g,%.17g,%.17g,%.17g\n", rows_[i][0], rows_[i][1], rows_[i][2], rows_[i][3]);
      f << buf;
    }
  }
  void write_text(const char* name, const std::string& text) { std::ofstream(dir_ / name) << text; }
  std::string p(const char* name) const { return (dir_ / name).string(); }

  const obms_test::TempDir tmp_{"obms-ran-cli"};
  const fs::path dir_ = tmp_.dir();
  std::vector<std::vector<double>> rows_;
};

TEST_F(RanCli, TrainPrintsSummaryAndWritesALoadableModel) {
  const CliRun r = run("train --inputs 2 --outputs 2 " + p("all.csv") + " -o " + p("m.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto summary = nlohmann::json::parse(r.out);
  EXPECT_EQ(summary["samples"], 400);
  auto model = learn::load_model(p("m.json"));
  ASSERT_TRUE(model.ok());
  EXPECT_EQ(summary["units"], model->network.units());
  EXPECT_GT(model->network.units(), 10u);
  EXPECT_EQ(model->network.observations(), 400u);
}

TEST_F(RanCli, ContinuedTrainingEqualsUninterruptedBitForBit) {
  for (const std::string extra : {"", "--preset platt", "--set prune=1 --set prune_window=20"}) {
    ASSERT_EQ(run("train --inputs 2 --outputs 2 " + extra + " " + p("all.csv") + " -o " + p("whole.json")).status, 0);
    ASSERT_EQ(run("train --inputs 2 --outputs 2 " + extra + " " + p("first.csv") + " -o " + p("half.json")).status, 0);
    const CliRun r = run("train --inputs 2 --outputs 2 --model " + p("half.json") + " " + p("second.csv") + " -o " +
                      p("cont.json"));
    ASSERT_EQ(r.status, 0) << r.out;
    auto whole = learn::load_model(p("whole.json"));
    auto cont = learn::load_model(p("cont.json"));
    ASSERT_TRUE(whole.ok() && cont.ok());
    auto a = learn::model_to_json(*whole).value();
    auto b = learn::model_to_json(*cont).value();
    a.erase("meta");
    b.erase("meta");
    EXPECT_EQ(a.dump(), b.dump()) << extra;  // arrays are base64 of the exact bits
    const CliRun pa = run("predict " + p("whole.json") + " " + p("all.csv"));
    const CliRun pb = run("predict " + p("cont.json") + " " + p("all.csv"));
    EXPECT_EQ(pa.out, pb.out);
  }
}

TEST_F(RanCli, PredictPrintsFullPrecisionEqualToTheLibrary) {
  ASSERT_EQ(run("train --inputs 2 --outputs 2 " + p("first.csv") + " -o " + p("m.json")).status, 0);
  const CliRun r = run("predict " + p("m.json") + " " + p("all.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  auto model = learn::load_model(p("m.json"));
  ASSERT_TRUE(model.ok());
  std::istringstream lines(r.out);
  std::string line;
  std::size_t i = 0;
  for (; std::getline(lines, line); ++i) {
    ASSERT_LT(i, rows_.size());
    double y[2];
    model->network.predict(std::span<const double>(rows_[i].data(), 2), y);
    double a = 0, b = 0;
    ASSERT_EQ(std::sscanf(line.c_str(), "%lf,%lf", &a, &b), 2) << line;
    EXPECT_EQ(a, y[0]);
    EXPECT_EQ(b, y[1]);
  }
  EXPECT_EQ(i, rows_.size());
}

TEST_F(RanCli, PredictReadsOnlyTheFirstDColumns) {
  ASSERT_EQ(run("train --inputs 2 --outputs 2 " + p("all.csv") + " -o " + p("m.json")).status, 0);
  write_text("x.csv", "0.1,0.2\n0.1,0.2,99,hello-not-read-as-number-is-still-bad\n");
  CliRun r = run("predict " + p("m.json") + " " + p("x.csv"));
  EXPECT_NE(r.status, 0);
  write_text("x.csv", "0.1,0.2\n0.1,0.2,99,98\n");
  r = run("predict " + p("m.json") + " " + p("x.csv"));
  ASSERT_EQ(r.status, 0) << r.out;
  std::istringstream lines(r.out);
  std::string l1, l2;
  std::getline(lines, l1);
  std::getline(lines, l2);
  EXPECT_EQ(l1, l2);
  write_text("x.csv", "0.1\n");
  r = run("predict " + p("m.json") + " " + p("x.csv"));
  EXPECT_NE(r.status, 0);
  EXPECT_NE(r.out.find("x.csv:1"), std::string::npos) << r.out;
}

TEST_F(RanCli, MalformedCsvNamesTheLine) {
  write_text("bad.csv", "0.1,0.2,0.3,0.4\n0.1,0.2,0.3\n");
  CliRun r = run("train --inputs 2 --outputs 2 " + p("bad.csv") + " -o " + p("m.json"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("bad.csv:2"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("expected 4 columns, got 3"), std::string::npos) << r.out;
  write_text("bad.csv", "0.1,0.2,0.3,0.4\n\n0.1,abc,0.3,0.4\n");
  r = run("train --inputs 2 --outputs 2 " + p("bad.csv") + " -o " + p("m.json"));
  EXPECT_NE(r.out.find("bad.csv:3"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("'abc'"), std::string::npos) << r.out;
  write_text("bad.csv", "0.1,0.2,0.3,1.5\n");
  r = run("train --inputs 2 --outputs 2 " + p("bad.csv") + " -o " + p("m.json"));
  EXPECT_NE(r.out.find("outside [-1, 1]"), std::string::npos) << r.out;
  write_text("bad.csv", "0.1,nan,0.3,0.4\n");
  r = run("train --inputs 2 --outputs 2 " + p("bad.csv") + " -o " + p("m.json"));
  EXPECT_NE(r.out.find("bad.csv:1"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(p("m.json")));  // nothing written on error
}

TEST_F(RanCli, BadParametersAndModelsAreClearErrors) {
  CliRun r = run("train --inputs 2 --outputs 2 --set etta=0.1 " + p("all.csv") + " -o " + p("m.json"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("etta"), std::string::npos) << r.out;
  r = run("train --inputs 2 --outputs 2 --set eta " + p("all.csv") + " -o " + p("m.json"));
  EXPECT_NE(r.out.find("NAME=VALUE"), std::string::npos) << r.out;
  write_text("junk.json", "{\"format\": \"obms-ran-model\", \"version\": 1");
  r = run("info " + p("junk.json"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("junk.json"), std::string::npos) << r.out;
  r = run("predict " + p("junk.json") + " " + p("all.csv"));
  EXPECT_EQ(r.status, 1);
  ASSERT_EQ(run("train --inputs 2 --outputs 2 " + p("first.csv") + " -o " + p("m.json")).status, 0);
  r = run("train --inputs 3 --outputs 2 --model " + p("m.json") + " " + p("all.csv") + " -o " + p("n.json"));
  EXPECT_EQ(r.status, 1);
  EXPECT_NE(r.out.find("--inputs 3"), std::string::npos) << r.out;
}

TEST_F(RanCli, InfoDescribesTheModel) {
  ASSERT_EQ(run("train --inputs 2 --outputs 2 --preset platt " + p("all.csv") + " -o " + p("m.json")).status, 0);
  const CliRun r = run("info " + p("m.json"));
  ASSERT_EQ(r.status, 0) << r.out;
  const auto doc = nlohmann::json::parse(r.out);
  EXPECT_EQ(doc["observations"], 400);
  EXPECT_EQ(doc["params"]["criterion"], "error_norm");
  EXPECT_EQ(doc["input_dim"], 2);
  EXPECT_GT(doc["units"].get<int>(), 0);
}

}  // namespace

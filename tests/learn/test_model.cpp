// Model files: bit-exact round trip, exact continuation, atomic writes and
// every kind of bad file (learn/README.md, "Model file format").
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <unistd.h>

#include "learn/model.hpp"
#include "tests/support/temp_dir.hpp"

namespace {

namespace fs = std::filesystem;
using learn::Model;
using learn::Normalization;
using learn::Ran;
using learn::RanParams;
using learn::RanState;

bool bit_equal(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

void expect_same_state(const Ran& a, const Ran& b) {
  const RanState sa = a.state();
  const RanState sb = b.state();
  EXPECT_EQ(sa.input_dim, sb.input_dim);
  EXPECT_EQ(sa.output_dim, sb.output_dim);
  EXPECT_EQ(sa.observations, sb.observations);
  EXPECT_TRUE(bit_equal(sa.centres, sb.centres));
  EXPECT_TRUE(bit_equal(sa.widths, sb.widths));
  EXPECT_TRUE(bit_equal(sa.weights, sb.weights));
  EXPECT_TRUE(bit_equal(sa.bias, sb.bias));
  EXPECT_EQ(sa.prune_counters, sb.prune_counters);
  EXPECT_TRUE(bit_equal(sa.covariance, sb.covariance));
  EXPECT_EQ(a.params(), b.params());
}

// A deterministic stream on a 3-input, 2-output function.
std::vector<std::vector<double>> stream(int count, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<std::vector<double>> rows;
  for (int i = 0; i < count; ++i) {
    const double a = u(rng), b = u(rng), c = u(rng);
    rows.push_back({a, b, c, std::sin(2 * a) * std::cos(b) * 0.8, std::tanh(a * c + b)});
  }
  return rows;
}

void train(Ran& net, const std::vector<std::vector<double>>& rows, std::size_t from, std::size_t to) {
  for (std::size_t i = from; i < to; ++i) {
    (void)net.learn(std::span<const double>(rows[i].data(), 3), std::span<const double>(rows[i].data() + 3, 2));
  }
}

Model trained_model(RanParams p, int samples = 300) {
  Ran net(3, 2, p);
  train(net, stream(samples, 1), 0, static_cast<std::size_t>(samples));
  return Model{net, Normalization::identity(3, 2), nlohmann::json{{"robot", "sim"}}, {}};
}

// Each test gets a fresh directory, removed at its end.
class ModelFile : public ::testing::Test {
 protected:
  const obms_test::TempDir tmp_{"obms-learn-test"};
  const fs::path dir_ = tmp_.dir();
};

TEST_F(ModelFile, SaveLoadRoundTripIsBitExact) {
  for (RanParams p : {RanParams::paper(), RanParams::platt()}) {
    const Model m = trained_model(p);
    ASSERT_GT(m.network.units(), 5u);
    ASSERT_TRUE(learn::save_model(m, dir_ / "m.json").ok());
    auto back = learn::load_model(dir_ / "m.json");
    ASSERT_TRUE(back.ok()) << back.error().message;
    expect_same_state(m.network, back->network);
    EXPECT_EQ(back->normalization, m.normalization);
    EXPECT_EQ(back->meta, m.meta);
  }
}

TEST_F(ModelFile, RoundTripKeepsAwkwardDoublesExactly) {
  RanState s;
  s.input_dim = 2;
  s.output_dim = 1;
  s.observations = 12345678901ULL;
  s.centres = {-0.0, std::numeric_limits<double>::denorm_min(), 0.1, std::nextafter(1.0, 2.0)};
  s.widths = {1e-150, 0.1 + 0.2};
  s.weights = {-1e308, 1.0 / 3.0};
  s.bias = {std::numeric_limits<double>::min()};
  RanParams p;
  p.eta = 0.1 + 0.2;  // not representable in short decimal
  auto net = Ran::from_state(p, s);
  ASSERT_TRUE(net.ok()) << net.error().message;
  const Model m{*net, Normalization::identity(2, 1), {}, {}};
  auto text = learn::model_to_string(m);
  ASSERT_TRUE(text.ok());
  auto back = learn::model_from_string(*text);
  ASSERT_TRUE(back.ok()) << back.error().message;
  expect_same_state(m.network, back->network);
  EXPECT_TRUE(std::signbit(back->network.centres()[0]));
}

TEST_F(ModelFile, PruningAndEkfStateRoundTrip) {
  RanParams prune;
  prune.prune = true;
  prune.prune_window = 20;
  RanParams ekf;
  ekf.update = learn::Update::ekf;
  ekf.eps_min = 0.5;  // a small network: the covariance is (K + m(K+D))^2
  ekf.eps_max = 0.8;
  for (RanParams p : {prune, ekf}) {
    const Model m = trained_model(p, 150);
    auto text = learn::model_to_string(m);
    ASSERT_TRUE(text.ok());
    auto back = learn::model_from_string(*text);
    ASSERT_TRUE(back.ok()) << back.error().message;
    expect_same_state(m.network, back->network);
  }
}

TEST_F(ModelFile, ContinuedTrainingEqualsUninterruptedTraining) {
  RanParams prune;
  prune.prune = true;
  prune.prune_window = 15;
  RanParams ekf;
  ekf.update = learn::Update::ekf;
  ekf.eps_min = 0.5;  // keeps m small so the test stays fast under sanitizers
  ekf.eps_max = 0.8;
  const auto rows = stream(240, 3);
  for (RanParams p : {RanParams::paper(), RanParams::platt(), prune, ekf}) {
    Ran whole(3, 2, p);
    train(whole, rows, 0, rows.size());
    EXPECT_GT(whole.units(), 3u);
    Ran first(3, 2, p);
    train(first, rows, 0, 100);
    ASSERT_TRUE(learn::save_model(Model{first, Normalization::identity(3, 2), {}, {}}, dir_ / "half.json").ok());
    auto loaded = learn::load_model(dir_ / "half.json");
    ASSERT_TRUE(loaded.ok()) << loaded.error().message;
    train(loaded->network, rows, 100, rows.size());
    expect_same_state(whole, loaded->network);
  }
}

TEST_F(ModelFile, SaveIsAtomicAndLeavesNoTemporaryFiles) {
  const Model a = trained_model(RanParams::paper(), 50);
  const Model b = trained_model(RanParams::paper(), 200);
  ASSERT_TRUE(learn::save_model(a, dir_ / "m.json").ok());
  ASSERT_TRUE(learn::save_model(b, dir_ / "m.json").ok());
  std::size_t files = 0;
  for (const auto& e : fs::directory_iterator(dir_)) {
    (void)e;
    ++files;
  }
  EXPECT_EQ(files, 1u);
  auto back = learn::load_model(dir_ / "m.json");
  ASSERT_TRUE(back.ok());
  EXPECT_EQ(back->network.observations(), 200u);
}

// A save killed between mkstemp and rename leaves ".NAME.tmp-XXXXXX"; obms
// removes such leftovers at start-up, but not a save in progress elsewhere
// (a fresh file) nor anything that merely looks similar.
TEST_F(ModelFile, StaleTemporariesAreRemovedAndNothingElse) {
  const Model a = trained_model(RanParams::paper(), 50);
  ASSERT_TRUE(learn::save_model(a, dir_ / "m.json").ok());
  auto touch = [&](const std::string& name, std::chrono::seconds age) {
    std::ofstream(dir_ / name) << "{\"partial";
    fs::last_write_time(dir_ / name, fs::file_time_type::clock::now() - age);
  };
  touch(".m.json.tmp-AbC123", std::chrono::seconds(3600));   // stale: removed
  touch(".x.json.tmp-zzzzzz", std::chrono::seconds(120));    // stale: removed
  touch(".m.json.tmp-Fresh1", std::chrono::seconds(0));      // a save in progress: kept
  touch("notes.tmp-abcdef", std::chrono::seconds(3600));     // not a dot file: kept
  touch(".m.json.tmp-toolong", std::chrono::seconds(3600));  // not mkstemp's six: kept
  auto removed = learn::remove_stale_temporaries(dir_);
  ASSERT_TRUE(removed.ok()) << removed.error().message;
  EXPECT_EQ(removed->size(), 2u);
  EXPECT_FALSE(fs::exists(dir_ / ".m.json.tmp-AbC123"));
  EXPECT_FALSE(fs::exists(dir_ / ".x.json.tmp-zzzzzz"));
  EXPECT_TRUE(fs::exists(dir_ / ".m.json.tmp-Fresh1"));
  EXPECT_TRUE(fs::exists(dir_ / "notes.tmp-abcdef"));
  EXPECT_TRUE(fs::exists(dir_ / ".m.json.tmp-toolong"));
  EXPECT_TRUE(learn::load_model(dir_ / "m.json").ok());
  auto none = learn::remove_stale_temporaries(dir_ / "missing");
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(none->empty());
}

TEST_F(ModelFile, SaveIntoMissingDirectoryFailsCleanly) {
  const Model a = trained_model(RanParams::paper(), 50);
  auto r = learn::save_model(a, dir_ / "no" / "such" / "m.json");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "io");
  EXPECT_NE(r.error().message.find("no/such"), std::string::npos);
}

TEST_F(ModelFile, SaveRejectsNormalisationOfTheWrongSize) {
  const Model a{Ran(3, 2), Normalization::identity(4, 2), {}, {}};
  auto r = learn::save_model(a, dir_ / "m.json");
  ASSERT_FALSE(r.ok());
  EXPECT_FALSE(fs::exists(dir_ / "m.json"));
}

TEST_F(ModelFile, MissingFileIsAnIoErrorNamingThePath) {
  auto r = learn::load_model(dir_ / "absent.json");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "io");
  EXPECT_NE(r.error().message.find("absent.json"), std::string::npos);
}

// --- Bad files ---------------------------------------------------------------

nlohmann::json good_doc() {
  auto doc = learn::model_to_json(trained_model(RanParams::paper(), 100));
  EXPECT_TRUE(doc.ok());
  return *doc;
}

std::string error_of(const std::string& text) {
  auto r = learn::model_from_string(text);
  EXPECT_FALSE(r.ok()) << "accepted a bad model";
  return r.ok() ? std::string() : r.error().code + ": " + r.error().message;
}

std::string error_of(const nlohmann::json& doc) { return error_of(doc.dump()); }

TEST(BadModel, TruncatedAtAnyPointIsRejected) {
  const std::string text = good_doc().dump(1);
  for (std::size_t cut : {std::size_t{0}, std::size_t{1}, text.size() / 3, text.size() / 2, text.size() - 2}) {
    EXPECT_NE(error_of(text.substr(0, cut)).find("bad_model"), std::string::npos) << "cut at " << cut;
  }
}

TEST(BadModel, NotJson) {
  EXPECT_NE(error_of(std::string("hello, I am not a model")).find("not valid JSON"), std::string::npos);
  EXPECT_NE(error_of(std::string("[1, 2, 3]")).find("not a JSON object"), std::string::npos);
}

TEST(BadModel, WrongVersionAndFormat) {
  auto doc = good_doc();
  doc["version"] = 4;  // version 3 is the newest (a mirror with signs); 1 and 2 still load
  const std::string e = error_of(doc);
  EXPECT_NE(e.find("bad_version"), std::string::npos);
  EXPECT_NE(e.find("version 4"), std::string::npos);
  doc = good_doc();
  doc["format"] = "something-else";
  EXPECT_NE(error_of(doc).find("format"), std::string::npos);
  doc = good_doc();
  doc["algorithm"] = "mlp";
  EXPECT_NE(error_of(doc).find("algorithm"), std::string::npos);
}

TEST(BadModel, EveryMissingFieldIsNamed) {
  for (const char* field : {"format", "version", "algorithm", "params", "input_dim", "output_dim", "units",
                            "observations", "normalization", "centres", "widths", "weights", "bias"}) {
    auto doc = good_doc();
    doc.erase(field);
    const std::string e = error_of(doc);
    EXPECT_NE(e.find(field), std::string::npos) << e;
    EXPECT_NE(e.find("missing"), std::string::npos) << e;
  }
  for (const char* field : {"eta", "gamma", "criterion", "prune_window"}) {
    auto doc = good_doc();
    doc["params"].erase(field);
    EXPECT_NE(error_of(doc).find(std::string("params.") + field), std::string::npos);
  }
}

TEST(BadModel, WrongDimensions) {
  auto doc = good_doc();
  doc["input_dim"] = 4;  // centres no longer m*D doubles, normalisation has 3 inputs
  EXPECT_NE(error_of(doc).find("normalization.inputs"), std::string::npos);
  doc = good_doc();
  doc["units"] = doc["units"].get<int>() + 1;
  EXPECT_NE(error_of(doc).find("centres"), std::string::npos);
  doc = good_doc();
  doc["output_dim"] = 0;
  EXPECT_NE(error_of(doc).find("output_dim"), std::string::npos);
  doc = good_doc();
  doc["normalization"]["outputs"].erase(1);
  EXPECT_NE(error_of(doc).find("normalization.outputs"), std::string::npos);
  doc = good_doc();
  doc["input_dim"] = -3;
  EXPECT_NE(error_of(doc).find("input_dim"), std::string::npos);
}

// Replace one double of a base64 array by `value`.
nlohmann::json with_double(nlohmann::json doc, const char* field, std::size_t index, double value) {
  auto s = learn::model_from_json(doc);
  EXPECT_TRUE(s.ok());
  RanState st = s->network.state();
  std::vector<double>* v = std::string(field) == "widths" ? &st.widths : std::string(field) == "weights" ? &st.weights : &st.centres;
  (*v)[index] = value;
  // Re-encode that array with the model's own writer by building a twin with
  // the value patched in bypassing validation: encode by hand.
  std::string bytes(reinterpret_cast<const char*>(v->data()), v->size() * sizeof(double));
  static const char* abc = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  std::size_t i = 0;
  auto byte = [&](std::size_t at) { return static_cast<unsigned>(static_cast<unsigned char>(bytes[at])); };
  for (; i + 3 <= bytes.size(); i += 3) {
    const unsigned x = (byte(i) << 16) | (byte(i + 1) << 8) | byte(i + 2);
    for (int sh : {18, 12, 6, 0}) out += abc[(x >> sh) & 63];
  }
  if (bytes.size() - i == 1) {
    const unsigned x = byte(i) << 16;
    out += abc[(x >> 18) & 63];
    out += abc[(x >> 12) & 63];
    out += "==";
  } else if (bytes.size() - i == 2) {
    const unsigned x = (byte(i) << 16) | (byte(i + 1) << 8);
    for (int sh : {18, 12, 6}) out += abc[(x >> sh) & 63];
    out += "=";
  }
  doc[field] = out;
  return doc;
}

TEST(BadModel, NonFiniteValues) {
  const auto doc = good_doc();
  EXPECT_TRUE(learn::model_from_json(with_double(doc, "weights", 0, 0.25)).ok());  // the patcher itself works
  std::string e = error_of(with_double(doc, "weights", 3, std::numeric_limits<double>::quiet_NaN()));
  EXPECT_NE(e.find("weights"), std::string::npos) << e;
  EXPECT_NE(e.find("not finite"), std::string::npos) << e;
  e = error_of(with_double(doc, "centres", 1, std::numeric_limits<double>::infinity()));
  EXPECT_NE(e.find("centres"), std::string::npos) << e;
  e = error_of(with_double(doc, "widths", 0, -0.5));
  EXPECT_NE(e.find("widths[0]"), std::string::npos) << e;
  auto bad = doc;
  bad["params"]["eta"] = nullptr;  // how JSON writers spell NaN
  EXPECT_NE(error_of(bad).find("params.eta"), std::string::npos);
  bad = doc;
  bad["params"]["gamma"] = 1.5;
  EXPECT_NE(error_of(bad).find("gamma"), std::string::npos);
}

TEST(BadModel, CorruptArraysAndTypes) {
  auto doc = good_doc();
  doc["centres"] = "!!!!";
  EXPECT_NE(error_of(doc).find("base64"), std::string::npos);
  doc = good_doc();
  doc["widths"] = std::string(doc["widths"]).substr(4);
  EXPECT_NE(error_of(doc).find("widths"), std::string::npos);
  doc = good_doc();
  doc["bias"] = nlohmann::json::array({0.1, 0.2});
  EXPECT_NE(error_of(doc).find("bias"), std::string::npos);
  doc = good_doc();
  doc["params"]["update"] = "newton";
  EXPECT_NE(error_of(doc).find("params.update"), std::string::npos);
  doc = good_doc();
  doc["normalization"]["inputs"][0]["encoding"] = "cubic";
  EXPECT_NE(error_of(doc).find("encoding"), std::string::npos);
  doc = good_doc();
  doc["meta"] = 5;
  EXPECT_NE(error_of(doc).find("meta"), std::string::npos);
}

TEST(BadModel, PruningCountersAndCovarianceMustMatchTheParameters) {
  RanParams prune;
  prune.prune = true;
  auto doc = *learn::model_to_json(trained_model(prune, 80));
  doc.erase("prune_counters");
  EXPECT_NE(error_of(doc).find("prune_counters"), std::string::npos);
  RanParams ekf;
  ekf.update = learn::Update::ekf;
  ekf.eps_min = 0.3;
  doc = *learn::model_to_json(trained_model(ekf, 80));
  doc.erase("covariance");
  EXPECT_NE(error_of(doc).find("covariance"), std::string::npos);
}

TEST_F(ModelFile, BadFileOnDiskNamesThePathAndLoadsNothing) {
  const std::string text = learn::model_to_string(trained_model(RanParams::paper(), 100)).value();
  {
    std::ofstream out(dir_ / "cut.json", std::ios::binary);
    out << text.substr(0, text.size() / 2);
  }
  auto r = learn::load_model(dir_ / "cut.json");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, "bad_model");
  EXPECT_NE(r.error().message.find("cut.json"), std::string::npos);
}

}  // namespace

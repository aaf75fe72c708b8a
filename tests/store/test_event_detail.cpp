// The events table's `detail` builders (store/event_detail.hpp) give the
// objects SCHEMA.md's "Kinds written by obms" table lists, key for key, and
// what retraining reads back (the model actions).

#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "store/event_detail.hpp"

namespace {

using nlohmann::json;

std::vector<std::string> detail_keys(const std::string& text) {
  std::vector<std::string> out;
  const json doc = json::parse(text);  // named: items() refers to it
  for (const auto& [k, v] : doc.items()) out.push_back(k);
  return out;
}

TEST(EventDetail, EachKindHasTheKeysTheSchemaLists) {
  using V = std::vector<std::string>;
  EXPECT_EQ(detail_keys(store::detail::mode("teleop", "idle", "request")), (V{"mode", "previous", "reason"}));
  EXPECT_EQ(detail_keys(store::detail::units(12, 2)), (V{"added", "units"}));
  EXPECT_EQ(detail_keys(store::detail::fault("board silent")), (V{"message"}));
  EXPECT_EQ(detail_keys(store::detail::lease(3, 7)), (V{"lease_epoch", "lease_holder"}));
  EXPECT_EQ(detail_keys(store::detail::model_replaced("reset", "{}")), (V{"action", "learner"}));
  EXPECT_EQ(detail_keys(store::detail::compass_reference(12.5)), (V{"action", "heading_deg"}));
  EXPECT_EQ(detail_keys(store::detail::teaching({}, "session_start")),
            (V{"bound_rad_s", "cause", "enabled", "max_wheel_speed_rad_s", "perturb_max", "perturb_max_default",
               "perturb_seed", "perturb_tau_s", "perturb_turn", "sigma_rad_s"}));
}

TEST(EventDetail, ValuesAreTheOnesGiven) {
  const json m = json::parse(store::detail::mode("estop", "teleop", "bumper"));
  EXPECT_EQ(m["mode"], "estop");
  EXPECT_EQ(m["previous"], "teleop");
  EXPECT_EQ(m["reason"], "bumper");
  EXPECT_EQ(json::parse(store::detail::model_consolidated()), (json{{"action", "consolidate"}}));
  EXPECT_EQ(json::parse(store::detail::model_replaced("load", "{\"x\":1}"))["learner"], "{\"x\":1}");
  // The perturbation in rad/s and whether it acts, from the fractions.
  const json t = json::parse(store::detail::teaching({0.1, 0.3, 0.25, true, 9, 6.0}, "set_learning"));
  EXPECT_DOUBLE_EQ(t["sigma_rad_s"].get<double>(), 0.6);
  EXPECT_DOUBLE_EQ(t["bound_rad_s"].get<double>(), 1.5);
  EXPECT_TRUE(t["enabled"]);
  EXPECT_EQ(t["cause"], "set_learning");
  EXPECT_FALSE(json::parse(store::detail::teaching({0.0, 0.3, 0.0, true, 1, 6.0}, "session_start"))["enabled"]);
}

}  // namespace

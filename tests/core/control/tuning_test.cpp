// `pealab tune`: deterministic for a fixed seed (whatever the thread count), within budget, and
// the committed tuned presets are embedded and valid.
#include <gtest/gtest.h>

#include "experiment/tuning.hpp"
#include "json/experiment_json.hpp"
#include "json/suite_json.hpp"
#include "presets/presets.hpp"
#include "suite/suite_runner.hpp"

namespace pealab {
namespace {

TEST(Tuning, SameSeedSamePresetTwice) {
  const auto a = suite::tune_controller("pid_dob", 6, 42, 2);
  const auto b = suite::tune_controller("pid_dob", 6, 42, 2);
  const auto c = suite::tune_controller("pid_dob", 6, 42, 1);
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.params, c.params);  // thread timing does not matter
  EXPECT_EQ(a.cost, c.cost);
  EXPECT_EQ(a.evaluations, 6);
  EXPECT_LE(a.cost, a.paper_cost);  // Table 1 is candidate 0: the result is never worse
  const auto d = suite::tune_controller("pid_dob", 6, 43, 2);
  EXPECT_NE(a.params, d.params);  // and the seed matters
}

TEST(Tuning, PresetJsonRoundTrips) {
  const auto r = suite::tune_controller("olnn_smc", 2, 1, 2);
  const auto doc = json::tuned_preset_json("olnn_smc", r, 2, 1);
  const auto* info = find_controller("olnn_smc");
  const auto back = json::parse_params(doc["params"], info->schema, default_params(*info), "params");
  EXPECT_EQ(back, r.params);
  EXPECT_EQ(doc["tuning"]["seed"], 1);
  EXPECT_EQ(doc["tuning"]["budget"], 2);
}

TEST(Tuning, EveryTunedParameterIsInTheSchema) {
  for (const char* t : {"pid_dob", "asmc", "olnn_smc"}) {
    const auto* info = find_controller(t);
    for (const auto& d : tuning_space(t)) {
      const auto i = find_param(info->schema, d.name);
      ASSERT_TRUE(i) << d.name;
      EXPECT_TRUE(param_in_range(info->schema[*i], d.lo)) << d.name;
      EXPECT_TRUE(param_in_range(info->schema[*i], d.hi)) << d.name;
    }
  }
  EXPECT_TRUE(tuning_space("open_loop").empty());
}

TEST(Presets, CommittedTunedPresetsAreEmbeddedAndValid) {
  for (const char* t : {"pid_dob", "asmc", "olnn_smc"}) {
    const auto p = presets::tuned_params(t);
    ASSERT_TRUE(p) << t;
    const auto* doc = presets::tuned_document(t);
    EXPECT_EQ((*doc)["type"], t);
    EXPECT_EQ((*doc)["tuning"]["budget"], (*presets::tuned_document("pid_dob"))["tuning"]["budget"]);  // same budget
    const auto js = presets::presets_json(t);
    EXPECT_TRUE(js.contains("paper") && js.contains("tuned"));
  }
}

}  // namespace
}  // namespace pealab

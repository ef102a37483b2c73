// controller.preset resolved at the JSON edge (the preset's params as the base, explicit params
// over them, the name kept as provenance), a study whose base names a preset with the controller
// type as an axis, and metrics.periods (the window follows the reference's period) with the
// warning for a window shorter than one period.
#include <gtest/gtest.h>

#include "experiment/config_warnings.hpp"
#include "json/experiment_json.hpp"
#include "json/preset_json.hpp"
#include "json/study_json.hpp"

namespace pealab::json {
namespace {

using nlohmann::json;

// Two presets: "lab" for pid_dob, "fast" for pid_dob and olnn_smc (a type without it has none).
PresetLookup presets() {
  return [](const std::string& name, const std::string& type) -> std::optional<json> {
    if (name == "lab" && type == "pid_dob") return json{{"kp", 1.5}, {"ki", 200.0}};
    if (name == "fast" && type == "pid_dob") return json{{"kp", 2.0}};
    if (name == "fast" && type == "olnn_smc") return json::object();
    if (name == "other" && type == "pid_dob") throw ConfigError("controller.preset", "preset 'other' holds asmc gains");
    return std::nullopt;
  };
}

ExperimentConfig resolved(json j, const PresetLookup& l, std::string* name = nullptr) {
  const std::string n = resolve_preset(j, l);
  if (name) *name = n;
  return parse_experiment(j);
}

std::string field_of(const json& j, const PresetLookup& l) {
  try {
    resolved(j, l);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<none>";
}

double param(const ExperimentConfig& c, const std::string& name) {
  const auto& schema = find_controller(c.controller.type)->schema;
  return c.controller.params[*find_param(schema, name)];
}

TEST(PresetAtTheEdge, PresetParamsAreTheBaseAndExplicitOnesWin) {
  std::string name;
  const auto c = resolved(json::parse(R"({"controller": {"type": "pid_dob", "preset": "lab", "params": {"ki": 7}}})"), presets(), &name);
  EXPECT_EQ(name, "lab");
  EXPECT_EQ(param(c, "kp"), 1.5);
  EXPECT_EQ(param(c, "ki"), 7.0);
  // No preset named: nothing to resolve, the document is left as it was.
  json plain = json::parse(R"({"controller": {"type": "pid_dob", "params": {"kp": 3}}})");
  const json before = plain;
  EXPECT_EQ(resolve_preset(plain, presets()), "");
  EXPECT_EQ(plain, before);
  json null_preset = json::parse(R"({"controller": {"type": "pid_dob", "preset": null}})");
  EXPECT_EQ(resolve_preset(null_preset, presets()), "");
  EXPECT_FALSE(null_preset["controller"].contains("preset"));
}

TEST(PresetAtTheEdge, BadPresetsNameTheField) {
  const auto l = presets();
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "pid_dob", "preset": "nope"}})"), l), "controller.preset");
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "asmc", "preset": "lab"}})"), l), "controller.preset");
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "pid_dob", "preset": 3}})"), l), "controller.preset");
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "pid_dob", "preset": ""}})"), l), "controller.preset");
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "pid_dob", "preset": "other"}})"), l), "controller.preset");
  // Where no presets are available (no lookup), a named preset is refused, not ignored.
  EXPECT_EQ(field_of(json::parse(R"({"controller": {"type": "pid_dob", "preset": "lab"}})"), PresetLookup{}), "controller.preset");
  // parse_experiment itself knows no preset: an unresolved one is an unknown field.
  EXPECT_THROW(parse_experiment(json::parse(R"({"controller": {"type": "pid_dob", "preset": "lab"}})")), ConfigError);
}

TEST(PresetAtTheEdge, StudyBaseWithAPresetAndTheControllerTypeAsAnAxis) {
  const json spec = json::parse(R"({"name": "tuned vs tuned", "base": {"controller": {"type": "pid_dob", "preset": "fast"},
      "reference": {"type": "sine"}, "duration": 2, "metrics": {"periods": 1}},
      "grid": {"controller.type": ["pid_dob", "olnn_smc"], "reference.frequency": [1, 10]}})");
  const Study s = Study::parse(spec, {}, presets());
  ASSERT_EQ(s.size(), 4u);
  EXPECT_EQ(s.preset(), "fast");
  for (std::size_t k = 0; k < s.size(); ++k) {
    const auto c = s.experiment(k);
    EXPECT_NEAR(c.metrics.to - c.metrics.from, 1.0 / c.reference.frequency, 1e-12) << k;
    if (c.controller.type == "pid_dob") EXPECT_EQ(param(c, "kp"), 2.0);
  }
  // A type the preset does not cover: the point is named.
  json bad = spec;
  bad["grid"]["controller.type"] = {"pid_dob", "asmc"};
  try {
    Study::parse(bad, {}, presets());
    FAIL() << "asmc has no preset 'fast'";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.field(), "controller.preset");
    EXPECT_NE(std::string(e.what()).find("asmc"), std::string::npos) << e.what();
  }
}

TEST(MetricsPeriods, TheWindowIsTheLastNPeriods) {
  const auto c = parse_experiment(json::parse(R"({"duration": 25, "reference": {"type": "sine", "frequency": 0.1},
      "metrics": {"periods": 2}})"));
  EXPECT_DOUBLE_EQ(c.metrics.from, 5.0);
  EXPECT_DOUBLE_EQ(c.metrics.to, 25.0);
  const json canon = to_json(c);
  EXPECT_EQ(canon["metrics"]["from"], 5.0);
  EXPECT_EQ(parse_experiment(canon).metrics.from, 5.0) << "the canonical form (the window it made) parses back";
  json both = json::parse(R"({"duration": 25, "reference": {"type": "sine", "frequency": 0.1}, "metrics": {"periods": 2, "from": 5, "to": 25}})");
  EXPECT_EQ(parse_experiment(both).metrics.from, 5.0) << "from/to that agree with periods are accepted";
  const auto multi = parse_experiment(json::parse(R"({"reference": {"type": "multisine",
      "tones": [{"amplitude": 1, "frequency": 4}, {"amplitude": 1, "frequency": 2}]}, "metrics": {"periods": 3}})"));
  EXPECT_DOUBLE_EQ(multi.metrics.from, 5.0 - 1.5) << "the slowest tone sets the period";
}

TEST(MetricsPeriods, ErrorsNameTheFieldAndTheAllowedRange) {
  const auto err = [](const char* text) -> ConfigError {
    try {
      parse_experiment(json::parse(text));
    } catch (const ConfigError& e) {
      return e;
    }
    return ConfigError("<none>", "");
  };
  auto e = err(R"({"duration": 5, "reference": {"type": "sine", "frequency": 0.1}, "metrics": {"periods": 1}})");
  EXPECT_EQ(e.field(), "metrics.periods");
  EXPECT_NE(std::string(e.what()).find("allowed [0.5, 0.5]"), std::string::npos) << e.what();
  EXPECT_EQ(err(R"({"reference": {"type": "step"}, "metrics": {"periods": 1}})").field(), "metrics.periods");
  EXPECT_EQ(err(R"({"metrics": {"periods": 0}})").field(), "metrics.periods");
  EXPECT_EQ(err(R"({"metrics": {"periods": "2"}})").field(), "metrics.periods");
  EXPECT_EQ(err(R"({"metrics": {"periods": 2, "from": 1}})").field(), "metrics.from");
  EXPECT_EQ(err(R"({"metrics": {"periods": 2, "to": 4}})").field(), "metrics.to");
}

TEST(MetricsPeriods, AWindowShorterThanOnePeriodWarns) {
  const auto codes = [](const char* text) {
    std::vector<std::string> out;
    for (const auto& w : config_warnings(parse_experiment(json::parse(text)))) out.push_back(w.code);
    return out;
  };
  const std::vector<std::string> short_only{"short_window"};
  EXPECT_EQ(codes(R"({"reference": {"type": "sine", "frequency": 0.1}, "metrics": {"from": 4, "to": 5}})"), short_only);
  EXPECT_TRUE(codes(R"({"reference": {"type": "sine", "frequency": 1}, "metrics": {"from": 4, "to": 5}})").empty())
      << "one whole period is enough";
  EXPECT_TRUE(codes(R"({"duration": 25, "reference": {"type": "sine", "frequency": 0.1}, "metrics": {"periods": 2}})").empty());
  EXPECT_TRUE(codes(R"({"reference": {"type": "step"}, "metrics": {"from": 4, "to": 5}})").empty()) << "no period, no warning";
  const auto w = config_warnings(parse_experiment(json::parse(R"({"reference": {"type": "sine", "frequency": 0.1},
      "metrics": {"from": 4, "to": 5}})")));
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].field, "metrics");
  EXPECT_NE(w[0].message.find("periods"), std::string::npos) << w[0].message;
}

}  // namespace
}  // namespace pealab::json

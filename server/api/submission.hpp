#pragma once
// What POST /api/runs (and POST /api/validate) make of an experiment body before it is queued:
// `controller.preset` resolved to its params (explicit params override), the config parsed and
// range-checked, the scenario tag reconciled with the config (a paper scenario tag is kept only
// while the config still is that scenario; an untagged config that is one gets its tag), and the
// warnings a valid config may still deserve (Nyquist, stroke, sensor range, a dropped tag).
#include <array>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "db/run_store.hpp"
#include "json/experiment_json.hpp"
#include "json/preset_json.hpp"

namespace pealab::api {

using json::PresetLookup;

/// The codes of reconcile_scenario's warnings (the others: kConfigWarningCodes).
inline constexpr std::array<std::string_view, 2> kScenarioWarningCodes{"scenario_dropped", "scenario_derived"};

struct Submission {
  ExperimentConfig config;
  /// [{"code", "field", "message"}]: a code of kScenarioWarningCodes or kConfigWarningCodes
  nlohmann::json warnings = nlohmann::json::array();
  std::string preset;  ///< the preset the params came from, if any
};

/// Saved presets first, then the built-in ones ("paper", "tuned") of the controller; a saved
/// preset of another controller is a 400 naming controller.preset.
PresetLookup preset_lookup(db::RunStore& store);

/// Throws json::ConfigError (400, the field: controller.preset, controller.type, ...).
Submission prepare_submission(nlohmann::json body, const json::ParseLimits& limits, const PresetLookup& lookup);

/// The scenario part alone, for a config built in C++: fixes cfg.scenario and returns the
/// warning ({"code", "field", "message", "scenario"}), or null when the tag stands as it was.
nlohmann::json reconcile_scenario(ExperimentConfig& cfg);

}  // namespace pealab::api

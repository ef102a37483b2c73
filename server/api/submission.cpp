#include "api/submission.hpp"

#include "api/errors.hpp"
#include "experiment/config_warnings.hpp"
#include "experiment/paper_scenarios.hpp"
#include "json/diagnostics_json.hpp"
#include "json/preset_json.hpp"
#include "presets/presets.hpp"

namespace pealab::api {

using Json = nlohmann::json;

Json reconcile_scenario(ExperimentConfig& cfg) {
  if (!cfg.scenario.empty()) {
    const auto s = find_paper_scenario(cfg.scenario);
    if (!s) return nullptr;  // a user's own tag: theirs to keep
    const std::string departs = scenario_departure(cfg, *s);
    if (departs.empty()) return nullptr;
    const std::string old = cfg.scenario;
    cfg.scenario.clear();
    // A different paper scenario may still match (e.g. 10 Hz edited into the 1 Hz config).
    cfg.scenario = matching_paper_scenario(cfg);
    std::string msg = "edited: no longer the paper's " + old + " (" + departs + " differs)";
    msg += cfg.scenario.empty() ? "; the scenario tag was dropped" : "; tagged " + cfg.scenario + " instead";
    // The preset's title as the name would still say "sine 10 Hz": mark it.
    if (cfg.name == s->title) {
      cfg.name += " (edited)";
      msg += "; named '" + cfg.name + "'";
    }
    return {{"code", kScenarioWarningCodes[0]}, {"field", departs}, {"message", msg}, {"scenario", old}};
  }
  cfg.scenario = matching_paper_scenario(cfg);
  if (cfg.scenario.empty()) return nullptr;
  return {{"code", kScenarioWarningCodes[1]},
          {"field", "scenario"},
          {"message", "this config is the paper's " + cfg.scenario + ": tagged so"},
          {"scenario", cfg.scenario}};
}

PresetLookup preset_lookup(db::RunStore& store) {
  return [&store](const std::string& name, const std::string& type) -> std::optional<Json> {
    if (auto row = store.get_preset(name)) {
      if (row->controller != type)
        throw json::ConfigError("controller.preset", "preset '" + name + "' holds " + row->controller + " gains, not " + type);
      return Json::parse(row->params_json, nullptr, false);
    }
    const Json built_in = presets::presets_json(type);
    if (built_in.contains(name)) return built_in[name];
    return std::nullopt;
  };
}


Submission prepare_submission(Json body, const json::ParseLimits& limits, const PresetLookup& lookup) {
  Submission sub;
  sub.preset = json::resolve_preset(body, lookup);
  sub.config = json::parse_experiment(body, limits);
  if (Json note = reconcile_scenario(sub.config); !note.is_null()) sub.warnings.push_back(std::move(note));
  for (const auto& w : config_warnings(sub.config)) sub.warnings.push_back(json::to_json(w));
  return sub;
}

}  // namespace pealab::api

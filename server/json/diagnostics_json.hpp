#pragma once
// JSON views of run diagnostics and submission warnings (core/experiment/run_diagnostics,
// config_warnings): stored with a run's metrics and sent back from POST /api/runs.
#include <nlohmann/json.hpp>

#include "experiment/config_warnings.hpp"
#include "experiment/experiment.hpp"
#include "experiment/run_diagnostics.hpp"

namespace pealab::json {

/// {"samples", "dac_rail_fraction", "chatter_fraction", "chatter_threshold", "du_max",
///  "adc_range_fraction", "warnings": ["saturated" | "chattering" | "adc_range", ...]}
nlohmann::json to_json(const RunDiagnostics& d);
/// {"code", "field", "message"}
nlohmann::json to_json(const ConfigWarning& w);
/// A finished experiment's metrics over its window with their `diagnostics` (rails, chattering,
/// ADC ends over the same window): what a stored run, `pealab run` and a study point all report.
nlohmann::json result_metrics(const Experiment& exp);

}  // namespace pealab::json

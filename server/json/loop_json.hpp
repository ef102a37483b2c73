#pragma once
// JSON of frequency responses and measured loops (GET /api/runs/{id}/frf and /loop, presets'
// and the suite's "margins"). Non-finite numbers are null.
#include <nlohmann/json.hpp>

#include "experiment/probe.hpp"
#include "experiment/run_diagnostics.hpp"
#include "signal/frf.hpp"
#include "signal/loop_response.hpp"

namespace pealab::json {

/// {"f", "mag_db", "phase_deg", "coherence", "valid", "averages", "input_psd"}: one array each,
/// one entry per bin.
nlohmann::json to_json(const FrequencyResponse& r);
/// {"gm_db", "pm_deg", "ms_db", "mt_db", "f_crossover", "f_ms", "f_gm"}
nlohmann::json to_json(const LoopMargins& m);
/// {"at", "S", "T", "PS" | "KS", "margins"}
nlohmann::json to_json(const LoopResponse& l);
/// {"from", "to", "samples", "periods"}
nlohmann::json to_json(const ProbeWindow& w);
/// The warnings of a frequency-response answer: [{"code": "saturated", "message"}] when more
/// than DiagnosticLimits::rail_warn of the analysed samples sit at a DAC rail (the loop is not
/// the linear one there), else [].
nlohmann::json response_warnings(const RunDiagnostics& d);

}  // namespace pealab::json

#pragma once
// Controller presets: "paper" = the schema defaults (Table 1), tuned = the committed output of
// `pealab tune` (server/presets/tuned/<type>.json for the nominal stage,
// server/presets/tuned/<stage>/<type>.json for another), embedded into the binary at build time.
// Which stage a document was tuned on is its own "tuning": {"stage"} (nominal when absent); a
// baseline's document with "params": {"feedforward" > 0} is its two-degree-of-freedom preset
// (kept beside the one without, e.g. tuned/pid_dob.json and tuned/pid_dob_ff.json).
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "experiment/paper_suite.hpp"

namespace pealab::presets {

/// The committed tuned preset document of a type for a tuning stage, exactly as `pealab tune`
/// printed it ({"type", "gains": "tuned", "params": {...}, "tuning": {...}, "convergence": {...}}),
/// or nullptr.
const nlohmann::json* tuned_document(std::string_view type, std::string_view stage = "nominal", bool feedforward = false);
/// Tuned params object {"name": value, ...} of a type and stage, or nullopt.
std::optional<nlohmann::json> tuned(std::string_view type, std::string_view stage = "nominal", bool feedforward = false);
/// Tuned params in schema order (validated against the schema), or nullopt.
std::optional<std::vector<double>> tuned_params(std::string_view type, std::string_view stage = "nominal",
                                                bool feedforward = false);
/// True when every controller of the suite has a preset for the gain set (always for paper).
bool has_gain_set(Gains g);
/// What a `gains` choice (CLI --gains, POST /api/suites {"gains"}) names: a gain set id, "both"
/// (paper and tuned) or "all" (paper and every tuned set with committed presets; the ids of the
/// sets left out are added to `left_out`). nullopt for anything else.
std::optional<std::vector<Gains>> gain_choice(std::string_view name, std::vector<std::string>* left_out = nullptr);
/// The allowed `gains` choices: the gain set ids, then "both" and "all".
std::vector<std::string> gain_choices();
/// Table 1 params object of a type (schema defaults); empty object for an unknown type.
nlohmann::json paper(std::string_view type);
/// {"paper": {...}, <declared presets>, "tuned": {...}, "tuned_realistic": {...}, "tuned_ff": {...},
/// "tuned_realistic_ff": {...}} for GET /api/controllers (a key only where a preset exists; "_ff"
/// the baseline's preset with its feedforward).
nlohmann::json presets_json(std::string_view type);
/// Lookup for paper_suite_jobs().
TunedParamsLookup tuned_lookup();
/// The tuning behind the given tuned gain sets, for the suite's JSON:
/// {"<gain set id>": {"<type>" | "<type>_ff": {"stage", "budget", "seed", "cost", "paper_cost",
///  "tuned", "fixed", "max_ms_db", "feedforward", "margins", "objectives", "convergence": {...}
///  (to_json(ConvergenceReport); absent for a single-seed preset)}}}.
nlohmann::json tuning_json(std::span<const Gains> gains);

}  // namespace pealab::presets

#pragma once
// JSON of the paper suite (`pealab suite paper --json`, GET /api/suites/{id}) and of tuned
// presets (`pealab tune`).
#include <nlohmann/json.hpp>
#include <string_view>

#include "experiment/paper_suite.hpp"
#include "experiment/tuning.hpp"

namespace pealab::json {

/// {"controller", "scenario", "gains", "variant" (stage variant | "identification"), "stage"
///  (the stage variant it ran on), "window": {"id", "label", "from", "to"} (s), "status",
///  "metrics": {...}, "finals": {...}, "paper": {"e_rl", "e_rms"} | {"e_max"} (Table 2, nominal
///  rows only)}
nlohmann::json to_json(const SuiteRow& row);
/// {"id", "text", "gains", "holds", "evidence", "origin": "paper" | "pealab"}
nlohmann::json to_json(const Claim& claim);
/// {"rows": [...], "claims": [...]}
nlohmann::json to_json(const SuiteReport& report);

/// The preset document `pealab tune` prints and server/presets/tuned/<type>.json holds:
/// {"type", "gains": "tuned", "params": {all schema params}, "tuning": {"method", "objective",
///  "budget", "seed", "evaluations", "cost", "paper_cost", "tuned": [searched names]}}
nlohmann::json tuned_preset_json(std::string_view type, const TuneResult& r, int budget, std::uint64_t seed);
/// The same for a multi-seed tuning (`pealab tune --seeds`): params and "tuning" are the best
/// seed's, "tuning" also names the target ("stage", "scenarios", "fixed", "max_ms_db",
/// "step_emax_weight", the objective in words), and "convergence" holds the report of every seed
/// (to_json(ConvergenceReport)).
nlohmann::json tuned_preset_json(std::string_view type, const TuneResult& best, const ConvergenceReport& report,
                                 const TuningTarget& target);

/// The tuning objective in words (preset documents' "tuning": {"objective"}).
std::string objective_text(const TuningTarget& target);

/// {"rule", "budget_per_dim", "dims", "budget", "stage", "late_share", "best_seed", "spread",
///  "worst_late_improvement", "seeds": [{"seed", "cost", "paper_cost", "evaluations",
///  "late_improvement", "steps": [[evaluation, best], ...]}]}
nlohmann::json to_json(const ConvergenceReport& report);
/// Parses to_json(ConvergenceReport)'s document; throws std::invalid_argument naming the JSON
/// path of a missing or ill-typed field.
ConvergenceReport convergence_from_json(const nlohmann::json& j, const std::string& path = "convergence");

}  // namespace pealab::json

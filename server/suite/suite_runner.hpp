#pragma once
// Runs the paper suite and the tuner on several threads (core stays single-threaded and pure).
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string_view>
#include <vector>

#include "experiment/paper_suite.hpp"
#include "experiment/tuning.hpp"

namespace pealab::suite {

/// Runs every job (longest first, `threads` workers, 0 = all cores); results in job order.
std::vector<SuiteJobResult> run_suite_jobs(const std::vector<SuiteJob>& jobs, unsigned threads = 0);

/// `pealab tune`: tune() with a batch evaluator that spreads (candidate x scenario) runs over
/// `threads` workers. Deterministic for a fixed seed and budget, whatever the thread count.
/// `target` picks the scenarios and stage; `observe` sees progress and may stop the search.
TuneResult tune_controller(std::string_view type, int budget, std::uint64_t seed, unsigned threads = 0,
                           const TuningTarget& target = {}, const TuneObserver& observe = {});

/// A fair multi-seed tuning: one tune_controller() per seed, in order (each on `threads`
/// workers), the same budget for each.
struct MultiSeedTune {
  std::vector<TuneResult> results;  ///< per seed, in the order given
  ConvergenceReport report;         ///< report.best indexes results too
  const TuneResult& best() const { return results.at(report.best); }
};
/// Runs `seeds` (non-empty) with `budget` evaluations each; `budget_per_dim` is recorded in the
/// report when the budget came from fair_budget() (0 otherwise). `observe` sees each seed's
/// progress (its evaluations count within that seed); `on_seed` is told when a seed finishes.
/// Throws std::invalid_argument as tune_controller() does, or for an empty seed list.
MultiSeedTune tune_seeds(std::string_view type, int budget, std::span<const std::uint64_t> seeds, unsigned threads = 0,
                         const TuningTarget& target = {}, int budget_per_dim = 0, const TuneObserver& observe = {},
                         const std::function<void(std::size_t, const TuneResult&)>& on_seed = {});

/// What a tuned preset's gains do on their tuning target: the probe's measured loop margins and
/// the objective with the sines alone and with the step weighted 1 (the two objectives the
/// campaign reports), from one set of runs on `threads` workers.
struct PresetEvaluation {
  std::optional<ProbeAnalysis> loop;  ///< nullopt when the probe run did not complete
  double cost_sines = 0.0;            ///< target's scenarios, Ms limit as the target's
  double cost_with_step = 0.0;        ///< the same with step_emax_weight 1
};
PresetEvaluation evaluate_preset(std::string_view type, std::span<const double> params, const TuningTarget& target,
                                 unsigned threads = 0);

}  // namespace pealab::suite

#pragma once
// Fair gain tuning (`pealab tune`): one objective, one method and one budget for every
// controller. Pure and deterministic: candidates are costed through a caller-supplied batch
// evaluator (the server runs a batch on several threads; the result depends only on the costs,
// never on thread timing).
//
// Objective: the mean over the paper's four sine scenarios (steady windows) of
//   log10(e_rms / 1 um) + 2 * (share of the window the DAC is saturated)
//     + max(0, log10(du_max / 0.1 V))   (chattering: largest input jump between samples),
// a diverged run costing 4 (as if e_rms were 10 mm). Optionally weighted with the hybrid test's
// e_max after the input step (TuningTarget::step_emax_weight w: the weighted mean with weight w
// for log10(e_max / 1 um) + 2 * saturated share over 2.5-5 s).
// Robustness: each candidate's loop is measured by the probe run of experiment/loop_probe; a
// peak sensitivity Ms above TuningTarget::max_ms_db (default 6 dB, Ms <= 2) makes it infeasible:
// its cost is 4 + min(1, (Ms - limit)/10 dB), above every feasible candidate that does not
// diverge, and lower the closer it is to the limit (the search finds its way back).
// Method: random search over the controller's tuning space (log-uniform where the range spans
// decades) with the Table 1 point as candidate 0, for half the budget; then Nelder-Mead in the
// normalised box from the best point (restarted with a smaller simplex when it collapses) for
// the other half. Budget = number of candidate evaluations (each = 4 scenario runs).
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "control/controller.hpp"
#include "experiment/experiment.hpp"
#include "experiment/experiment_config.hpp"

namespace pealab {

/// The searched parameters of a controller type, from its descriptor (model parameters stay at
/// the identified values; empty for open_loop or unknown types).
std::span<const TuneDim> tuning_space(std::string_view type) noexcept;

/// The scenario tag of tuning's step run (the hybrid test over its after-the-step window).
inline constexpr std::string_view kStepRunId = "hybrid_2+5hz_after_step";

/// The default robustness limit: Ms <= 2 (6 dB), a common limit (e.g. systune's margin goals).
inline constexpr double kDefaultMaxMsDb = 6.0;

/// What candidates are costed on: paper scenario ids (empty = the four sines) on a named stage
/// variant (experiment/stage_variants.hpp), under the Ms limit, with the step's weight.
struct TuningTarget {
  std::vector<std::string> scenarios;
  std::string stage = "nominal";
  /// Parameters held at a value and left out of the search (e.g. {"feedforward", 0}: the paper's
  /// one-degree-of-freedom PID+DOB).
  std::vector<std::pair<std::string, double>> fixed;
  /// dB: a candidate whose measured Ms exceeds it is infeasible; +inf: no probe run, no limit.
  double max_ms_db = kDefaultMaxMsDb;
  /// Weight of the hybrid test's e_max after the step beside the scenarios (each weight 1).
  double step_emax_weight = 0.0;
};

/// The dimensions a search over `target` moves: the type's tuning space without the fixed ones.
std::vector<TuneDim> searched_dims(std::string_view type, const TuningTarget& target = {});
/// The point the search starts from and every candidate's unsearched values: the schema defaults
/// (Table 1) with the target's fixed values. Throws std::invalid_argument naming an unknown
/// parameter or a value out of its schema range.
std::vector<double> base_params(std::string_view type, const TuningTarget& target = {});

/// The objective's runs for one candidate: the target's scenarios with `params`, then the step
/// run (when weighted; its metrics window is the one after the step) and the loop probe (when
/// limited). Throws std::invalid_argument naming an unknown scenario id or stage variant.
std::vector<ExperimentConfig> tuning_runs(std::string_view type, std::span<const double> params,
                                          const TuningTarget& target = {});
/// Cost of one finished scenario run (see the objective above).
double run_cost(const Experiment& exp) noexcept;

/// What one finished run of tuning_runs() contributes to its candidate's cost.
struct RunScore {
  enum class Role { kScenario, kStep, kProbe } role = Role::kScenario;
  double cost = 0.0;     ///< kScenario: run_cost; kStep: log10(e_max after the step) + 2 saturated share
  double ms_db = NAN;    ///< kProbe: the measured Ms (+inf when the probe run failed)
};
/// The score of a finished run of tuning_runs() (its role from its scenario tag).
RunScore score_run(const Experiment& exp);
/// A candidate's cost from the scores of its runs (any order of roles; same order, same result).
double candidate_cost(std::span<const RunScore> scores, const TuningTarget& target);
/// Throws std::runtime_error with the controller's own message when a tuning run's controller
/// faulted (a plugin that threw): such a candidate has no cost, and the search stops saying why
/// instead of scoring a divergence.
void throw_if_faulted(Experiment& exp);
/// Runs the objective sequentially (reference evaluator): mean of run_cost over tuning_runs.
double tuning_cost(std::string_view type, std::span<const double> params, const TuningTarget& target = {});

/// Costs of a batch of candidates (full parameter vectors, schema order), same order.
using BatchCost = std::function<std::vector<double>(const std::vector<std::vector<double>>&)>;

struct TuneResult {
  std::vector<double> params;  ///< best candidate, schema order
  double cost = 0.0;           ///< its objective
  double paper_cost = 0.0;     ///< objective of the Table 1 point (candidate 0)
  int evaluations = 0;         ///< candidates costed (= budget unless cancelled)
  /// Convergence: history[i] = best objective after i + 1 evaluations (size = evaluations).
  std::vector<double> history;
  bool cancelled = false;      ///< the observer asked to stop; params/cost are the best so far
};

/// Where a search stands, after each batch of evaluations.
struct TuneProgress {
  int evaluations = 0;  ///< done so far
  int budget = 0;
  double best_cost = 0.0;
  /// Convergence so far: best objective after each evaluation (size = evaluations); valid only
  /// during the call (a live convergence plot copies it).
  std::span<const double> history;
};
/// Called after every batch (on the caller's thread); returning false stops the search early.
using TuneObserver = std::function<bool(const TuneProgress&)>;

/// Searches `type`'s tuning space (without the target's fixed parameters) with `budget`
/// evaluations from `seed`; every candidate holds the target's fixed values.
/// Throws std::invalid_argument for a type without a tuning space or a budget below 2.
TuneResult tune(std::string_view type, int budget, std::uint64_t seed, const BatchCost& cost,
                const TuneObserver& observe = {}, const TuningTarget& target = {});

// ---- Fair budgets and the convergence report -------------------------------------------------
//
// Budget rule: budget = B0 x D, D = the number of tuned dimensions of the controller. Each
// Nelder-Mead simplex costs D + 1 evaluations and a simplex generation (one reflection per
// vertex) about D, so a fixed B0 gives every controller the same number of simplex generations,
// and the random phase the same number of samples per dimension; an equal total budget would
// search 13 dimensions with 2.6x fewer evaluations per dimension than 5.

/// budget = per_dim x (dimensions searched for `target`); 0 for a type without a tuning space.
int fair_budget(std::string_view type, int per_dim, const TuningTarget& target = {});

/// One seed's search, summarised: the best-so-far curve as its steps (exact: the curve is a
/// non-increasing step function, so it is the list of evaluations where it improved, plus the
/// last evaluation), the final cost and how much the last quarter of the budget still gained.
struct SeedConvergence {
  std::uint64_t seed = 0;
  double cost = 0.0;        ///< final best objective
  double paper_cost = 0.0;  ///< Table 1's objective (candidate 0)
  int evaluations = 0;
  /// best after 75 % of the evaluations minus the final best (>= 0; objective units, i.e.
  /// decades of e_rms): near 0 = the search had stopped improving.
  double late_improvement = 0.0;
  /// (evaluation number, 1-based; best objective after it): the first evaluation, every
  /// improvement, and the last evaluation.
  std::vector<std::pair<int, double>> steps;
};

/// Share of the budget `late_improvement` looks at (the last quarter).
inline constexpr double kLateShare = 0.25;

/// Summary of one search's history (TuneResult::history); `max_steps` caps the step list (if
/// there are more improvements, evenly spaced ones are kept, with the first and the last).
SeedConvergence seed_convergence(std::uint64_t seed, const TuneResult& r, std::size_t max_steps = 200);

/// The convergence report of a multi-seed tuning of one controller on one target.
struct ConvergenceReport {
  int budget_per_dim = 0;  ///< B0 (0 when the budget was given directly)
  int dims = 0;            ///< D
  int budget = 0;          ///< per seed
  std::string stage = "nominal";
  std::vector<SeedConvergence> seeds;  ///< in the order run
  std::size_t best = 0;                ///< index into seeds of the lowest final cost (first on ties)
  /// max - min of the seeds' final costs (objective units; 0 for one seed).
  double spread() const noexcept;
  /// The largest late_improvement over the seeds.
  double worst_late_improvement() const noexcept;
};

/// Index of the best (lowest cost) result, the first on ties; 0 for an empty span.
std::size_t best_result(std::span<const TuneResult> results) noexcept;

}  // namespace pealab

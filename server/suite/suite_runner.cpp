#include "suite/suite_runner.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include "experiment/loop_probe.hpp"
#include "suite/parallel.hpp"

namespace pealab::suite {

namespace {
// Runs one job per index, the longest (most samples) first so the workers finish together.
template <class Cfg, class F>
void run_longest_first(const std::vector<Cfg>& configs, unsigned threads, F&& run_one) {
  std::vector<std::size_t> order(configs.size());
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
    return configs[a].total_steps() > configs[b].total_steps();
  });
  parallel_for(order.size(), worker_count(threads), [&](std::size_t k) { run_one(order[k]); });
}
}  // namespace

std::vector<SuiteJobResult> run_suite_jobs(const std::vector<SuiteJob>& jobs, unsigned threads) {
  std::vector<SuiteJobResult> results(jobs.size());
  std::vector<ExperimentConfig> configs;
  configs.reserve(jobs.size());
  for (const auto& j : jobs) configs.push_back(j.config);
  run_longest_first(configs, threads, [&](std::size_t i) { results[i] = run_suite_job(jobs[i]); });
  return results;
}

TuneResult tune_controller(std::string_view type, int budget, std::uint64_t seed, unsigned threads,
                           const TuningTarget& target, const TuneObserver& observe) {
  if (find_controller(type))  // a bad target throws before any run
    tuning_runs(type, base_params(type, target), target);
  const std::string t(type);
  BatchCost cost = [&](const std::vector<std::vector<double>>& candidates) {
    std::vector<ExperimentConfig> runs;
    std::vector<std::size_t> owner;
    for (std::size_t c = 0; c < candidates.size(); ++c)
      for (auto& cfg : tuning_runs(t, candidates[c], target)) {
        runs.push_back(std::move(cfg));
        owner.push_back(c);
      }
    std::vector<RunScore> scores(runs.size());
    run_longest_first(runs, threads, [&](std::size_t i) {
      Experiment exp(runs[i]);
      exp.run();
      throw_if_faulted(exp);
      scores[i] = score_run(exp);
    });
    // Combined in run order: the same floating-point result whatever the thread count.
    std::vector<std::vector<RunScore>> per(candidates.size());
    for (std::size_t i = 0; i < runs.size(); ++i) per[owner[i]].push_back(scores[i]);
    std::vector<double> costs(candidates.size());
    for (std::size_t c = 0; c < costs.size(); ++c) costs[c] = candidate_cost(per[c], target);
    return costs;
  };
  return tune(type, budget, seed, cost, observe, target);
}

MultiSeedTune tune_seeds(std::string_view type, int budget, std::span<const std::uint64_t> seeds, unsigned threads,
                         const TuningTarget& target, int budget_per_dim, const TuneObserver& observe,
                         const std::function<void(std::size_t, const TuneResult&)>& on_seed) {
  if (seeds.empty()) throw std::invalid_argument("seeds: give at least one seed");
  MultiSeedTune m;
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    m.results.push_back(tune_controller(type, budget, seeds[i], threads, target, observe));
    if (on_seed) on_seed(i, m.results.back());
    if (m.results.back().cancelled) break;  // the observer stopped the search: no further seeds
  }
  m.report.budget_per_dim = budget_per_dim;
  m.report.dims = static_cast<int>(searched_dims(type, target).size());
  m.report.budget = budget;
  m.report.stage = target.stage;
  for (std::size_t i = 0; i < m.results.size(); ++i) m.report.seeds.push_back(seed_convergence(seeds[i], m.results[i]));
  m.report.best = best_result(m.results);
  return m;
}

PresetEvaluation evaluate_preset(std::string_view type, std::span<const double> params, const TuningTarget& target,
                                 unsigned threads) {
  TuningTarget both = target;
  both.step_emax_weight = 1.0;
  if (!std::isfinite(both.max_ms_db)) both.max_ms_db = 1e9;  // measure the loop even without a limit
  const auto runs = tuning_runs(type, params, both);
  std::vector<RunScore> scores(runs.size());
  std::vector<std::optional<ProbeAnalysis>> loops(runs.size());
  run_longest_first(runs, threads, [&](std::size_t i) {
    Experiment exp(runs[i]);
    exp.run();
    scores[i] = score_run(exp);
    if (runs[i].scenario == kLoopProbeId && exp.status() == RunStatus::kCompleted) loops[i] = exp.loop_response();
  });
  PresetEvaluation e;
  for (const auto& l : loops)
    if (l) e.loop = l;
  std::vector<RunScore> sines;
  for (const auto& sc : scores)
    if (sc.role != RunScore::Role::kStep && (sc.role != RunScore::Role::kProbe || std::isfinite(target.max_ms_db)))
      sines.push_back(sc);
  e.cost_sines = candidate_cost(sines, target);
  TuningTarget with_step = target;
  with_step.step_emax_weight = 1.0;
  std::vector<RunScore> all;
  for (const auto& sc : scores)
    if (sc.role != RunScore::Role::kProbe || std::isfinite(target.max_ms_db)) all.push_back(sc);
  e.cost_with_step = candidate_cost(all, with_step);
  return e;
}

}  // namespace pealab::suite

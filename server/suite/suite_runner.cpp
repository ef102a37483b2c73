#include "suite/suite_runner.hpp"

#include <algorithm>
#include <cmath>
#include <exception>
#include <mutex>
#include <numeric>
#include <span>
#include <stdexcept>
#include <string>
#include <thread>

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

namespace {
// One search; its candidates' runs go to `pool` when given (shared by concurrent searches), else
// to `threads` workers of its own. The costs depend only on the runs, never on who ran them.
TuneResult tune_on(JobPool* pool, std::string_view type, int budget, std::uint64_t seed, unsigned threads,
                   const TuningTarget& target, const TuneObserver& observe, const TuningObjective& objective) {
  if (find_controller(type))  // a bad target throws before any run
    tuning_runs(type, base_params(type, target), target);
  const std::string t(type);
  BatchCost cost = [&](const std::vector<std::vector<double>>& candidates) {
    std::vector<ExperimentConfig> runs;
    std::vector<std::size_t> first(candidates.size() + 1, 0);  // runs of candidate c: [first[c], first[c + 1])
    for (std::size_t c = 0; c < candidates.size(); ++c) {
      for (auto& cfg : tuning_runs(t, candidates[c], target)) runs.push_back(std::move(cfg));
      first[c + 1] = runs.size();
    }
    std::vector<RunScore> scores(runs.size());
    // Longest first (most samples), so the workers finish together; metrics-only runs.
    std::vector<std::size_t> order(runs.size());
    std::iota(order.begin(), order.end(), 0);
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return runs[a].total_steps() > runs[b].total_steps();
    });
    const auto one = [&](std::size_t k) { scores[order[k]] = evaluate_run(runs[order[k]], objective); };
    if (pool) pool->run(order.size(), one);
    else parallel_for(order.size(), worker_count(threads), one);
    // Combined in run order: the same floating-point result whatever the thread count.
    std::vector<double> costs(candidates.size());
    for (std::size_t c = 0; c < candidates.size(); ++c)
      costs[c] = candidate_cost(std::span<const RunScore>(scores).subspan(first[c], first[c + 1] - first[c]), t,
                                candidates[c], target, objective);
    return costs;
  };
  return tune(type, budget, seed, cost, observe, target);
}
}  // namespace

TuneResult tune_controller(std::string_view type, int budget, std::uint64_t seed, unsigned threads,
                           const TuningTarget& target, const TuneObserver& observe, const TuningObjective& objective) {
  return tune_on(nullptr, type, budget, seed, threads, target, observe, objective);
}

MultiSeedTune tune_seeds(std::string_view type, int budget, std::span<const std::uint64_t> seeds, unsigned threads,
                         const TuningTarget& target, int budget_per_dim, const TuneObserver& observe,
                         const std::function<void(std::size_t, const TuneResult&)>& on_seed,
                         const TuningObjective& objective) {
  if (seeds.empty()) throw std::invalid_argument("seeds: give at least one seed");
  MultiSeedTune m;
  const unsigned workers = worker_count(threads);
  if (workers <= 1 || seeds.size() == 1) {
    for (std::size_t i = 0; i < seeds.size(); ++i) {
      m.results.push_back(tune_controller(type, budget, seeds[i], threads, target, observe, objective));
      if (on_seed) on_seed(i, m.results.back());
      if (m.results.back().cancelled) break;  // the observer stopped the search: no further seeds
    }
  } else {
    // Every seed's search at once, their runs on one pool of `workers` threads: the cores stay
    // busy through the one-candidate steps of Nelder-Mead. Each search is the sequential one.
    if (find_controller(type)) tuning_runs(type, base_params(type, target), target);
    JobPool pool(workers);
    std::mutex calls;  // observe and on_seed are called one at a time
    const TuneObserver serial = observe ? TuneObserver([&](const TuneProgress& p) {
      std::lock_guard lock(calls);
      return observe(p);
    })
                                        : TuneObserver{};
    std::vector<TuneResult> results(seeds.size());
    std::vector<std::exception_ptr> errors(seeds.size());
    std::vector<std::thread> searches;
    for (std::size_t i = 0; i < seeds.size(); ++i)
      searches.emplace_back([&, i] {
        try {
          results[i] = tune_on(&pool, type, budget, seeds[i], workers, target, serial, objective);
          std::lock_guard lock(calls);
          if (on_seed) on_seed(i, results[i]);
        } catch (...) {
          errors[i] = std::current_exception();
        }
      });
    for (auto& s : searches) s.join();
    for (auto& e : errors)
      if (e) std::rethrow_exception(e);
    m.results = std::move(results);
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

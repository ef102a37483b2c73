#include "experiment/tuning.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <random>
#include <stdexcept>
#include <string>

#include "common/param_schema.hpp"
#include "experiment/loop_probe.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/paper_suite.hpp"
#include "experiment/stage_variants.hpp"
#include "plant/pea_stage.hpp"

namespace pealab {

namespace {
constexpr double kDivergedCost = 4.0;
constexpr double kChatterFree = 0.1;  // V per sample

// Uniform [0, 1) from the raw 64-bit engine output: identical on every platform.
double uniform(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }

struct Space {
  std::string_view type;
  std::vector<TuneDim> dims;
  std::vector<std::size_t> index;  // schema index of each dim
  std::vector<bool> integer;       // the parameter takes whole numbers only (rounded)
  std::vector<double> base;        // Table 1 defaults with the target's fixed values

  std::vector<double> to_params(const std::vector<double>& z) const {
    std::vector<double> p = base;
    for (std::size_t i = 0; i < dims.size(); ++i) {
      const auto& d = dims[i];
      const double zi = std::clamp(z[i], 0.0, 1.0);
      p[index[i]] = d.log ? std::exp(std::log(d.lo) + zi * (std::log(d.hi) - std::log(d.lo))) : d.lo + zi * (d.hi - d.lo);
      if (integer[i]) p[index[i]] = std::clamp(std::round(p[index[i]]), std::ceil(d.lo), std::floor(d.hi));
    }
    return p;
  }
  std::vector<double> to_unit(const std::vector<double>& p) const {
    std::vector<double> z(dims.size());
    for (std::size_t i = 0; i < dims.size(); ++i) {
      const auto& d = dims[i];
      const double v = std::clamp(p[index[i]], d.lo, d.hi);
      z[i] = d.log ? (std::log(v) - std::log(d.lo)) / (std::log(d.hi) - std::log(d.lo)) : (v - d.lo) / (d.hi - d.lo);
    }
    return z;
  }
};
}  // namespace

std::span<const TuneDim> tuning_space(std::string_view type) noexcept {
  const ControllerDescriptor* d = find_controller(type);
  return d ? d->tuning : std::span<const TuneDim>{};
}

std::vector<TuneDim> searched_dims(std::string_view type, const TuningTarget& target) {
  std::vector<TuneDim> v;
  for (const auto& d : tuning_space(type))
    if (std::none_of(target.fixed.begin(), target.fixed.end(), [&](const auto& f) { return f.first == d.name; }))
      v.push_back(d);
  return v;
}

std::vector<double> base_params(std::string_view type, const TuningTarget& target) {
  const ControllerInfo* info = find_controller(type);
  if (!info) throw std::invalid_argument("unknown controller '" + std::string(type) + "'");
  auto p = default_params(*info);
  for (const auto& [name, value] : target.fixed) {
    const auto idx = find_param(info->schema, name);
    if (!idx) throw std::invalid_argument("fixed parameter '" + name + "' is not a parameter of " + std::string(type));
    if (!param_in_range(info->schema[*idx], value))
      throw std::invalid_argument("fixed parameter " + name + " = " + std::to_string(value) + " is out of range; allowed " +
                                  describe_range(info->schema[*idx]));
    p[*idx] = value;
  }
  if (auto e = check_controller_params(*info, p))
    throw std::invalid_argument("fixed parameters: " + e->field + ": " + e->message);
  return p;
}

std::vector<ExperimentConfig> tuning_runs(std::string_view type, std::span<const double> params,
                                          const TuningTarget& target) {
  const auto scenarios = paper_scenarios();
  auto wanted = [&](const std::string& id) {
    if (target.scenarios.empty()) return id.rfind("sine_", 0) == 0;
    return std::find(target.scenarios.begin(), target.scenarios.end(), id) != target.scenarios.end();
  };
  for (const auto& id : target.scenarios)
    if (std::none_of(scenarios.begin(), scenarios.end(), [&](const auto& s) { return s.id == id; }))
      throw std::invalid_argument("unknown scenario '" + id + "'; allowed: the ids of GET /api/presets");
  std::vector<ExperimentConfig> v;
  auto add = [&](ExperimentConfig c) {
    apply_stage_variant(c.backend, target.stage);
    c.controller.type = std::string(type);
    c.controller.params.assign(params.begin(), params.end());
    v.push_back(std::move(c));
  };
  for (const auto& s : scenarios)
    if (wanted(s.id)) add(s.config);
  if (target.step_emax_weight > 0.0) {  // the step run: its window is the one after the step
    auto c = find_paper_scenario(kHybridId)->config;
    const auto windows = suite_windows(kHybridId);
    c.metrics.from = windows.back().from;
    c.metrics.to = windows.back().to;
    c.scenario = std::string(kStepRunId);
    add(std::move(c));
  }
  if (std::isfinite(target.max_ms_db)) add(loop_probe_config());
  return v;
}

void throw_if_faulted(Experiment& exp) {
  if (const char* fault = exp.controller().fault()) throw std::runtime_error(fault);
}

double run_cost(const Experiment& exp) noexcept {
  if (exp.status() != RunStatus::kCompleted) return kDivergedCost;
  const Metrics m = exp.metrics();
  if (!(m.e_rms >= 0.0) || !std::isfinite(m.e_rms)) return kDivergedCost;
  const auto& c = exp.config();
  const double lo = c.backend.plant[PeaStage::kUMin], hi = c.backend.plant[PeaStage::kUMax];
  const double tol = 1e-9 * (hi - lo);
  const auto t = exp.trace().channel(0), u = exp.trace().channel(4);
  std::size_t n = 0, sat = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < c.metrics.from || t[i] >= c.metrics.to) continue;
    ++n;
    if (u[i] <= lo + tol || u[i] >= hi - tol) ++sat;
  }
  const double sat_share = n ? static_cast<double>(sat) / static_cast<double>(n) : 0.0;
  // Chattering: a decade of sample-to-sample input jumps beyond 0.1 V (4x the largest slew the
  // 10 Hz reference itself needs per 0.2 ms sample) costs as much as a decade of e_rms.
  const double chatter = std::max(0.0, std::log10(std::max(m.du_max, 1e-12) / kChatterFree));
  return std::log10(std::max(m.e_rms, 1e-7)) + 2.0 * sat_share + chatter;
}

RunScore score_run(const Experiment& exp) {
  const auto& sc = exp.config().scenario;
  RunScore s;
  if (sc == kLoopProbeId) {
    s.role = RunScore::Role::kProbe;
    s.ms_db = probe_ms_db(exp);
    return s;
  }
  if (sc == kStepRunId) {
    s.role = RunScore::Role::kStep;
    const Metrics m = exp.metrics();
    if (exp.status() != RunStatus::kCompleted || !std::isfinite(m.e_max)) {
      s.cost = kDivergedCost;
      return s;
    }
    s.cost = std::log10(std::max(m.e_max, 1e-7)) + 2.0 * exp.diagnostics().dac_rail_fraction;
    return s;
  }
  s.cost = run_cost(exp);
  return s;
}

double candidate_cost(std::span<const RunScore> scores, const TuningTarget& target) {
  double sum = 0.0, weight = 0.0, ms = NAN;
  bool probed = false;
  for (const auto& s : scores) {
    if (s.role == RunScore::Role::kProbe) {
      probed = true;
      ms = s.ms_db;
      continue;
    }
    const double w = s.role == RunScore::Role::kStep ? target.step_emax_weight : 1.0;
    sum += w * s.cost;
    weight += w;
  }
  if (probed && !(ms <= target.max_ms_db))  // infeasible: above every feasible, converging candidate
    return kDivergedCost + (std::isfinite(ms) ? std::min(1.0, (ms - target.max_ms_db) / 10.0) : 1.0);
  return weight > 0.0 ? sum / weight : kDivergedCost;
}

double tuning_cost(std::string_view type, std::span<const double> params, const TuningTarget& target) {
  std::vector<RunScore> scores;
  for (const auto& cfg : tuning_runs(type, params, target)) {
    Experiment exp(cfg);
    exp.run();
    throw_if_faulted(exp);
    scores.push_back(score_run(exp));
  }
  return candidate_cost(scores, target);
}

namespace {
struct SearchStopped {};  // thrown by the evaluator when the observer says stop
}  // namespace

TuneResult tune(std::string_view type, int budget, std::uint64_t seed, const BatchCost& cost,
                const TuneObserver& observe, const TuningTarget& target) {
  const auto dims = searched_dims(type, target);
  const ControllerInfo* info = find_controller(type);
  if (dims.empty() || !info) throw std::invalid_argument("no tuning space for controller '" + std::string(type) + "'");
  if (budget < 2) throw std::invalid_argument("budget must be at least 2");
  Space sp{type, dims, {}, {}, base_params(type, target)};
  for (const auto& d : dims) {
    const auto idx = find_param(info->schema, d.name);
    if (!idx) throw std::logic_error("tuning space names an unknown parameter");
    sp.index.push_back(*idx);
    sp.integer.push_back(info->schema[*idx].integer);
  }
  const std::size_t D = dims.size();
  std::mt19937_64 rng(seed);
  int used = 0;
  TuneResult res;
  std::vector<double> best_z;
  double best = INFINITY;
  auto eval = [&](const std::vector<std::vector<double>>& zs) {
    std::vector<std::vector<double>> ps;
    for (const auto& z : zs) ps.push_back(sp.to_params(z));
    auto c = cost(ps);
    for (std::size_t i = 0; i < zs.size(); ++i) {
      if (!std::isfinite(c[i])) c[i] = kDivergedCost;
      if (c[i] < best) {  // ties keep the earlier candidate: order-independent of threads
        best = c[i];
        best_z = zs[i];
      }
      res.history.push_back(best);
    }
    used += static_cast<int>(zs.size());
    if (observe && !observe(TuneProgress{used, budget, best, res.history})) throw SearchStopped{};
    return c;
  };
  try {

  // Phase 1: random search, Table 1 first.
  const int n_random = std::max(1, budget / 2);
  {
    // Batches of 32 give the observer regular progress; the candidates, their order and hence
    // the result are the same as one batch.
    constexpr int kBatch = 32;
    std::vector<std::vector<double>> zs{sp.to_unit(sp.base)};
    for (int i = 1; i < n_random; ++i) {
      std::vector<double> z(D);
      for (auto& v : z) v = uniform(rng);
      zs.push_back(std::move(z));
      if (static_cast<int>(zs.size()) == kBatch) { eval(zs); zs.clear(); }
    }
    if (!zs.empty()) eval(zs);
  }

  // Phase 2: Nelder-Mead (coefficients 1, 2, 1/2, 1/2) in the unit box, clamped at its faces.
  double step = 0.1;
  auto clamp01 = [](std::vector<double> z) {
    for (auto& v : z) v = std::clamp(v, 0.0, 1.0);
    return z;
  };
  while (budget - used >= 2) {
    std::vector<std::vector<double>> simplex{best_z};
    for (std::size_t i = 0; i < D && static_cast<int>(simplex.size()) <= budget - used - 1; ++i) {
      auto z = best_z;
      z[i] += z[i] + step <= 1.0 ? step : -step;
      simplex.push_back(z);
    }
    if (simplex.size() < D + 1) break;
    std::vector<double> f(D + 1);
    f[0] = best;
    {
      std::vector<std::vector<double>> rest(simplex.begin() + 1, simplex.end());
      const auto c = eval(rest);
      std::copy(c.begin(), c.end(), f.begin() + 1);
    }
    bool collapsed = false;
    while (budget - used >= 1 && !collapsed) {
      std::vector<std::size_t> ord(D + 1);
      std::iota(ord.begin(), ord.end(), 0);
      std::stable_sort(ord.begin(), ord.end(), [&](std::size_t a, std::size_t b) { return f[a] < f[b]; });
      const std::size_t ib = ord[0], iw = ord[D], is = ord[D - 1];
      double size = 0.0;
      for (std::size_t k = 0; k <= D; ++k)
        for (std::size_t i = 0; i < D; ++i) size = std::max(size, std::abs(simplex[k][i] - simplex[ib][i]));
      if (size < 1e-3) { collapsed = true; break; }
      std::vector<double> cen(D, 0.0);
      for (std::size_t k = 0; k <= D; ++k)
        if (k != iw)
          for (std::size_t i = 0; i < D; ++i) cen[i] += simplex[k][i] / static_cast<double>(D);
      auto along = [&](double coef) {
        std::vector<double> z(D);
        for (std::size_t i = 0; i < D; ++i) z[i] = cen[i] + coef * (simplex[iw][i] - cen[i]);
        return clamp01(z);
      };
      const auto zr = along(-1.0);
      const double fr = eval({zr})[0];
      if (fr < f[ib]) {
        if (budget - used >= 1) {
          const auto ze = along(-2.0);
          const double fe = eval({ze})[0];
          if (fe < fr) { simplex[iw] = ze; f[iw] = fe; } else { simplex[iw] = zr; f[iw] = fr; }
        } else { simplex[iw] = zr; f[iw] = fr; }
      } else if (fr < f[is]) {
        simplex[iw] = zr; f[iw] = fr;
      } else {
        if (budget - used < 1) break;
        const bool outside = fr < f[iw];
        const auto zc = along(outside ? -0.5 : 0.5);
        const double fc = eval({zc})[0];
        if (fc < (outside ? fr : f[iw])) {
          simplex[iw] = zc; f[iw] = fc;
        } else {  // shrink towards the best
          std::vector<std::vector<double>> zs;
          std::vector<std::size_t> which;
          for (std::size_t k = 0; k <= D && static_cast<int>(zs.size()) < budget - used; ++k) {
            if (k == ib) continue;
            std::vector<double> z(D);
            for (std::size_t i = 0; i < D; ++i) z[i] = simplex[ib][i] + 0.5 * (simplex[k][i] - simplex[ib][i]);
            zs.push_back(z);
            which.push_back(k);
          }
          if (zs.empty()) break;
          const auto c = eval(zs);
          for (std::size_t j = 0; j < which.size(); ++j) { simplex[which[j]] = zs[j]; f[which[j]] = c[j]; }
        }
      }
    }
    step *= 0.5;  // restart around the best point with a smaller simplex
    if (step < 1e-3) step = 0.1;
  }
  // Spend any remainder (budget too small for a simplex) on random candidates.
  while (used < budget) {
    std::vector<double> z(D);
    for (auto& v : z) v = uniform(rng);
    eval({z});
  }
  } catch (const SearchStopped&) {
    res.cancelled = true;
  }
  res.paper_cost = res.history.front();  // candidate 0 is Table 1's point
  res.params = sp.to_params(best_z);
  res.cost = best;
  res.evaluations = used;
  return res;
}

int fair_budget(std::string_view type, int per_dim, const TuningTarget& target) {
  return per_dim * static_cast<int>(searched_dims(type, target).size());
}

SeedConvergence seed_convergence(std::uint64_t seed, const TuneResult& r, std::size_t max_steps) {
  SeedConvergence s;
  s.seed = seed;
  s.cost = r.cost;
  s.paper_cost = r.paper_cost;
  s.evaluations = r.evaluations;
  const auto& h = r.history;
  if (h.empty()) return s;
  // Best after 75 % of the evaluations (at least the first), against the final best.
  const auto n = h.size();
  const auto at = static_cast<std::size_t>(std::ceil((1.0 - kLateShare) * static_cast<double>(n)));
  s.late_improvement = std::max(0.0, h[std::clamp<std::size_t>(at, 1, n) - 1] - h.back());
  std::vector<std::pair<int, double>> steps{{1, h[0]}};
  for (std::size_t i = 1; i < n; ++i)
    if (h[i] < h[i - 1]) steps.emplace_back(static_cast<int>(i + 1), h[i]);
  if (steps.back().first != static_cast<int>(n)) steps.emplace_back(static_cast<int>(n), h.back());
  if (max_steps >= 2 && steps.size() > max_steps) {
    std::vector<std::pair<int, double>> kept;
    for (std::size_t k = 0; k < max_steps; ++k)
      kept.push_back(steps[k * (steps.size() - 1) / (max_steps - 1)]);
    steps = std::move(kept);
  }
  s.steps = std::move(steps);
  return s;
}

double ConvergenceReport::spread() const noexcept {
  if (seeds.empty()) return 0.0;
  double lo = seeds[0].cost, hi = seeds[0].cost;
  for (const auto& s : seeds) {
    lo = std::min(lo, s.cost);
    hi = std::max(hi, s.cost);
  }
  return hi - lo;
}

double ConvergenceReport::worst_late_improvement() const noexcept {
  double w = 0.0;
  for (const auto& s : seeds) w = std::max(w, s.late_improvement);
  return w;
}

std::size_t best_result(std::span<const TuneResult> results) noexcept {
  std::size_t b = 0;
  for (std::size_t i = 1; i < results.size(); ++i)
    if (results[i].cost < results[b].cost) b = i;
  return b;
}

}  // namespace pealab

// `pealab tune`: deterministic for a fixed seed (whatever the thread count), within budget, and
// the committed tuned presets are embedded and valid.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "experiment/loop_probe.hpp"
#include "experiment/stage_variants.hpp"
#include "experiment/tuning.hpp"
#include "json/experiment_json.hpp"
#include "json/suite_json.hpp"
#include "presets/presets.hpp"
#include "suite/suite_runner.hpp"

namespace pealab {
namespace {

TEST(Tuning, SameSeedSamePresetTwice) {
  const auto a = suite::tune_controller("pid_dob", 6, 42, 2);
  const auto b = suite::tune_controller("pid_dob", 6, 42, 2);
  const auto c = suite::tune_controller("pid_dob", 6, 42, 1);
  EXPECT_EQ(a.params, b.params);
  EXPECT_EQ(a.params, c.params);  // thread timing does not matter
  EXPECT_EQ(a.cost, c.cost);
  EXPECT_EQ(a.evaluations, 6);
  EXPECT_LE(a.cost, a.paper_cost);  // Table 1 is candidate 0: the result is never worse
  const auto d = suite::tune_controller("pid_dob", 6, 43, 2);
  EXPECT_NE(a.params, d.params);  // and the seed matters
}

// A cheap synthetic objective over pid_dob's space: the distance of the normalised candidate from
// an interior point, so the search converges and the history can be checked without runs.
std::vector<double> bowl(const std::vector<std::vector<double>>& cands) {
  std::vector<double> c;
  for (const auto& p : cands) {
    double s = 0.0;
    for (double v : p) s += std::log1p(std::abs(v)) * std::log1p(std::abs(v));
    c.push_back(s);
  }
  return c;
}

TEST(Tuning, HistoryIsTheBestSoFarAfterEachEvaluation) {
  const auto r = tune("pid_dob", 100, 7, bowl);
  ASSERT_EQ(r.history.size(), 100u);
  EXPECT_EQ(r.history.front(), r.paper_cost);
  EXPECT_EQ(r.history.back(), r.cost);
  for (std::size_t i = 1; i < r.history.size(); ++i) EXPECT_LE(r.history[i], r.history[i - 1]);
  EXPECT_LT(r.cost, r.paper_cost);  // the bowl is not minimal at Table 1's point
  EXPECT_FALSE(r.cancelled);
}

TEST(Tuning, ObserverSeesProgressAndCanStopTheSearch) {
  std::vector<int> seen;
  const auto r = tune("pid_dob", 100, 7, bowl, [&](const TuneProgress& p) {
    seen.push_back(p.evaluations);
    EXPECT_EQ(p.budget, 100);
    return p.evaluations < 40;
  });
  EXPECT_TRUE(r.cancelled);
  ASSERT_FALSE(seen.empty());
  EXPECT_GE(seen.back(), 40);
  EXPECT_LT(seen.back(), 100);
  EXPECT_EQ(r.evaluations, seen.back());
  EXPECT_EQ(r.history.size(), static_cast<std::size_t>(r.evaluations));
  EXPECT_EQ(r.cost, r.history.back());
  // Stopping early changes nothing already done: the same prefix as the full search.
  const auto full = tune("pid_dob", 100, 7, bowl);
  for (std::size_t i = 0; i < r.history.size(); ++i) EXPECT_EQ(r.history[i], full.history[i]);
}

TEST(Tuning, TargetPicksScenariosAndStage) {
  const auto* info = find_controller("pid_dob");
  const auto p = default_params(*info);
  EXPECT_EQ(tuning_runs("pid_dob", p).size(), 5u);  // the four sines and the loop probe by default
  EXPECT_EQ(tuning_runs("pid_dob", p).back().scenario, kLoopProbeId);
  TuningTarget no_limit;
  no_limit.max_ms_db = INFINITY;
  EXPECT_EQ(tuning_runs("pid_dob", p, no_limit).size(), 4u);
  auto runs = tuning_runs("pid_dob", p, {{"sine_1hz", "hybrid_2+5hz"}, "perturbed"});
  ASSERT_EQ(runs.size(), 3u);
  runs.pop_back();  // the probe
  for (const auto& c : runs) EXPECT_EQ(c.backend.plant, perturbed_plant());
  EXPECT_THROW(tuning_runs("pid_dob", p, {{"sine_3hz"}, "nominal"}), std::invalid_argument);
  EXPECT_THROW(tuning_runs("pid_dob", p, {{}, "wobbly"}), std::invalid_argument);
  EXPECT_THROW(suite::tune_controller("pid_dob", 4, 1, 1, {{}, "wobbly"}), std::invalid_argument);
}

TEST(Tuning, PresetJsonRoundTrips) {
  const auto r = suite::tune_controller("olnn_smc", 2, 1, 2);
  const auto doc = json::tuned_preset_json("olnn_smc", r, 2, 1);
  const auto* info = find_controller("olnn_smc");
  const auto back = json::parse_params(doc["params"], info->schema, default_params(*info), "params");
  EXPECT_EQ(back, r.params);
  EXPECT_EQ(doc["tuning"]["seed"], 1);
  EXPECT_EQ(doc["tuning"]["budget"], 2);
}

// The fair budget rule: B0 evaluations per tuned dimension.
TEST(FairTuning, BudgetScalesWithTheTunedDimensions) {
  for (const char* t : {"pid_dob", "asmc", "olnn_smc"})
    EXPECT_EQ(fair_budget(t, 80), 80 * static_cast<int>(tuning_space(t).size())) << t;
  EXPECT_EQ(fair_budget("pid_dob", 80), 480);  // 6 dimensions, the feedforward's form one of them
  EXPECT_EQ(fair_budget("asmc", 80), 720);     // 9
  EXPECT_EQ(fair_budget("olnn_smc", 80), 1040);  // 13
  EXPECT_EQ(fair_budget("open_loop", 80), 0);
  // Without feedforward (the paper's baselines): that dimension is fixed, not searched.
  const TuningTarget no_ff{{}, "nominal", {{"feedforward", 0.0}}};
  EXPECT_EQ(fair_budget("pid_dob", 80, no_ff), 400);
  EXPECT_EQ(fair_budget("asmc", 80, no_ff), 640);
}

// Fixed parameters leave the search; integer ones are searched over whole numbers only.
TEST(Tuning, FixedAndIntegerParameters) {
  const auto* info = find_controller("pid_dob");
  const auto ff = *find_param(info->schema, "feedforward");
  std::vector<std::vector<double>> seen;
  const BatchCost record = [&](const std::vector<std::vector<double>>& c) {
    seen.insert(seen.end(), c.begin(), c.end());
    return bowl(c);
  };
  tune("pid_dob", 60, 3, record);
  bool one = false, two = false;
  for (const auto& p : seen) {
    EXPECT_TRUE(p[ff] == 1.0 || p[ff] == 2.0) << p[ff];  // {1, 2}: the two forms of feedforward
    one = one || p[ff] == 1.0;
    two = two || p[ff] == 2.0;
  }
  EXPECT_TRUE(one && two);
  seen.clear();
  const TuningTarget no_ff{{}, "nominal", {{"feedforward", 0.0}}};
  const auto r = tune("pid_dob", 60, 3, record, {}, no_ff);
  for (const auto& p : seen) EXPECT_EQ(p[ff], 0.0);
  EXPECT_EQ(r.params[ff], 0.0);
  EXPECT_EQ(searched_dims("pid_dob", no_ff).size(), 5u);
  EXPECT_THROW(base_params("pid_dob", {{}, "nominal", {{"wobble", 1.0}}}), std::invalid_argument);
  EXPECT_THROW(base_params("pid_dob", {{}, "nominal", {{"feedforward", 3.0}}}), std::invalid_argument);
  EXPECT_THROW(base_params("pid_dob", {{}, "nominal", {{"feedforward", 0.5}}}), std::invalid_argument);
}

// The Ms limit: over it a candidate is infeasible, ranked above every feasible one that does not
// diverge and lower the nearer it is to the limit; the limit off, the plain mean.
TEST(Tuning, MsLimitMakesACandidateInfeasible) {
  using R = RunScore::Role;
  const TuningTarget t;  // 6 dB
  const std::vector<RunScore> ok{{R::kScenario, -3.0}, {R::kScenario, -2.0}, {R::kProbe, 0.0, 5.9}};
  EXPECT_DOUBLE_EQ(candidate_cost(ok, t), -2.5);
  const std::vector<RunScore> near{{R::kScenario, -3.0}, {R::kProbe, 0.0, 7.0}};
  const std::vector<RunScore> far{{R::kScenario, -6.0}, {R::kProbe, 0.0, 13.0}};
  const std::vector<RunScore> lost{{R::kScenario, -6.0}, {R::kProbe, 0.0, INFINITY}};
  EXPECT_DOUBLE_EQ(candidate_cost(near, t), 4.1);
  EXPECT_DOUBLE_EQ(candidate_cost(far, t), 4.7);
  EXPECT_DOUBLE_EQ(candidate_cost(lost, t), 5.0);
  TuningTarget off;
  off.max_ms_db = INFINITY;
  const std::vector<RunScore> plain{{R::kScenario, -3.0}, {R::kScenario, -2.0}};
  EXPECT_DOUBLE_EQ(candidate_cost(plain, off), -2.5);
  // The step, weighted: (sines + w step) / (n + w).
  TuningTarget step = off;
  step.step_emax_weight = 2.0;
  const std::vector<RunScore> with_step{{R::kScenario, -3.0}, {R::kScenario, -2.0}, {R::kStep, -1.0}};
  EXPECT_DOUBLE_EQ(candidate_cost(with_step, step), (-3.0 - 2.0 - 2.0) / 4.0);
}

// The real thing: the probe measures Table 1's gentle PID+DOB below the limit and an aggressive
// one (of the order of the unconstrained nominal tuning: crossover ~400 Hz) above it.
TEST(Tuning, ProbeRunRanksAnAggressiveLoopInfeasible) {
  const auto* info = find_controller("pid_dob");
  auto p = default_params(*info);
  TuningTarget t;
  t.scenarios = {"sine_1hz"};
  EXPECT_LT(tuning_cost("pid_dob", p, t), 4.0);
  p[*find_param(info->schema, "kp")] = 19.5;
  p[*find_param(info->schema, "ki")] = 1.46e5;
  p[*find_param(info->schema, "kd")] = 0.1;
  p[*find_param(info->schema, "q_bandwidth_hz")] = 10.5;
  p[*find_param(info->schema, "v_bandwidth_hz")] = 961.0;
  EXPECT_GE(tuning_cost("pid_dob", p, t), 4.0);
  t.max_ms_db = INFINITY;
  EXPECT_LT(tuning_cost("pid_dob", p, t), 0.0);  // without the limit it tracks to the nanometre
  // The step run's window is the one after the step.
  t.step_emax_weight = 1.0;
  const auto runs = tuning_runs("pid_dob", p, t);
  ASSERT_EQ(runs.size(), 2u);
  EXPECT_EQ(runs[1].scenario, kStepRunId);
  EXPECT_DOUBLE_EQ(runs[1].metrics.from, 2.5);
  EXPECT_DOUBLE_EQ(runs[1].metrics.to, 5.0);
}

// The convergence summary of a history: exact steps, the last-quarter gain.
TEST(FairTuning, SeedConvergenceIsTheStepsOfTheBestSoFarCurve) {
  TuneResult r;
  r.history = {5, 5, 4, 4, 4, 3, 3, 2.5};  // 8 evaluations
  r.cost = 2.5;
  r.paper_cost = 5;
  r.evaluations = 8;
  const auto s = seed_convergence(9, r);
  EXPECT_EQ(s.seed, 9u);
  const std::vector<std::pair<int, double>> want{{1, 5}, {3, 4}, {6, 3}, {8, 2.5}};
  EXPECT_EQ(s.steps, want);
  EXPECT_DOUBLE_EQ(s.late_improvement, 3 - 2.5);  // best after 6 of 8 (75 %) minus the final
  r.history = {5, 4, 4, 4, 4, 4, 4, 4};
  r.cost = 4;
  EXPECT_EQ(seed_convergence(1, r).late_improvement, 0.0);  // converged: nothing gained late
  EXPECT_EQ(seed_convergence(1, r).steps.back(), (std::pair<int, double>{8, 4}));  // the last evaluation kept
  // Thinning keeps the first and the last steps.
  r.history.clear();
  for (int i = 0; i < 1000; ++i) r.history.push_back(1000.0 - i);
  r.cost = r.history.back();
  const auto thin = seed_convergence(1, r, 50);
  ASSERT_EQ(thin.steps.size(), 50u);
  EXPECT_EQ(thin.steps.front().first, 1);
  EXPECT_EQ(thin.steps.back().first, 1000);
}

// Several seeds: each seed's search is the single-seed search; the preset is the best seed's.
TEST(FairTuning, MultiSeedIsDeterministicAndKeepsTheBestSeed) {
  const std::uint64_t seeds[] = {3, 1, 2};
  const auto a = suite::tune_seeds("pid_dob", 6, seeds, 2, {}, 0);
  const auto b = suite::tune_seeds("pid_dob", 6, seeds, 1, {}, 0);
  ASSERT_EQ(a.results.size(), 3u);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(a.results[i].params, b.results[i].params);  // whatever the thread count
    EXPECT_EQ(a.results[i].history, b.results[i].history);
    const auto single = suite::tune_controller("pid_dob", 6, seeds[i], 2);
    EXPECT_EQ(a.results[i].params, single.params);  // the same search as tuning that seed alone
    EXPECT_EQ(a.report.seeds[i].seed, seeds[i]);
    EXPECT_LE(a.best().cost, a.results[i].cost);
  }
  EXPECT_EQ(a.report.best, b.report.best);
  EXPECT_EQ(a.report.budget, 6);
  EXPECT_EQ(a.report.dims, 6);
  double lo = 1e9, hi = -1e9;
  for (const auto& r : a.results) { lo = std::min(lo, r.cost); hi = std::max(hi, r.cost); }
  EXPECT_DOUBLE_EQ(a.report.spread(), hi - lo);
  EXPECT_THROW(suite::tune_seeds("pid_dob", 6, std::span<const std::uint64_t>{}, 1), std::invalid_argument);
}

TEST(FairTuning, PresetJsonRoundTripsWithItsConvergenceReport) {
  const std::uint64_t seeds[] = {1, 2};
  const TuningTarget target{{}, "perturbed"};
  const auto m = suite::tune_seeds("asmc", fair_budget("asmc", 1), seeds, 2, target, 1);
  const auto doc = json::tuned_preset_json("asmc", m.best(), m.report, target);
  // As written to disk and read back.
  const auto back_doc = nlohmann::json::parse(doc.dump(2));
  const auto* info = find_controller("asmc");
  EXPECT_EQ(json::parse_params(back_doc["params"], info->schema, default_params(*info), "params"), m.best().params);
  EXPECT_EQ(back_doc["tuning"]["stage"], "perturbed");
  EXPECT_EQ(back_doc["tuning"]["seed"], m.report.seeds[m.report.best].seed);
  EXPECT_EQ(back_doc["tuning"]["budget"], 9);
  const auto rep = json::convergence_from_json(back_doc["convergence"]);
  EXPECT_EQ(rep.budget_per_dim, 1);
  EXPECT_EQ(rep.dims, 9);
  EXPECT_EQ(rep.budget, 9);
  EXPECT_EQ(rep.stage, "perturbed");
  EXPECT_EQ(rep.best, m.report.best);
  ASSERT_EQ(rep.seeds.size(), 2u);
  for (std::size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(rep.seeds[i].seed, m.report.seeds[i].seed);
    EXPECT_EQ(rep.seeds[i].cost, m.report.seeds[i].cost);  // doubles survive the text round trip
    EXPECT_EQ(rep.seeds[i].late_improvement, m.report.seeds[i].late_improvement);
    EXPECT_EQ(rep.seeds[i].steps, m.report.seeds[i].steps);
    EXPECT_EQ(rep.seeds[i].steps.back().second, m.results[i].cost);
  }
  EXPECT_DOUBLE_EQ(back_doc["convergence"]["spread"].get<double>(), m.report.spread());
  // A damaged report names the field.
  auto bad = back_doc["convergence"];
  bad["seeds"][1]["steps"][0] = "x";
  try {
    json::convergence_from_json(bad);
    ADD_FAILURE() << "accepted a bad step";
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("convergence.seeds[1].steps[0]"), std::string::npos) << e.what();
  }
  bad = back_doc["convergence"];
  bad.erase("budget_per_dim");
  EXPECT_THROW(json::convergence_from_json(bad), std::invalid_argument);
}

// Every committed preset carries its convergence report, for its own stage, with its rule.
TEST(Presets, CommittedPresetsCarryTheirConvergenceReport) {
  for (const auto& g : gain_sets()) {
    if (g.stage.empty() || !presets::has_gain_set(g.gains)) continue;
    for (auto t : suite_controllers()) {
      const auto* doc = presets::tuned_document(t, g.stage);
      ASSERT_TRUE(doc) << t << " " << g.stage;
      ASSERT_TRUE(doc->contains("convergence")) << t << " " << g.stage;
      const auto rep = json::convergence_from_json((*doc)["convergence"]);
      EXPECT_EQ(rep.stage, g.stage);
      // D = the dimensions the preset says were searched.
      EXPECT_EQ(rep.dims, static_cast<int>((*doc)["tuning"]["tuned"].size())) << t;
      EXPECT_EQ(rep.budget, rep.budget_per_dim * rep.dims) << t << ": budget = B0 x D";
      EXPECT_GE(rep.seeds.size(), 3u) << t;
      EXPECT_EQ((*doc)["tuning"]["cost"].get<double>(), rep.seeds[rep.best].cost) << t << ": the best seed's preset";
      for (const auto& s : rep.seeds) EXPECT_LE(rep.seeds[rep.best].cost, s.cost);
    }
  }
  // The tuning JSON the suite carries is made of these reports.
  const Gains sets[] = {Gains::kPaper, Gains::kTuned};
  const auto tj = presets::tuning_json(sets);
  EXPECT_FALSE(tj.contains("paper"));
  ASSERT_TRUE(tj.contains("tuned"));
  for (auto t : suite_controllers()) {
    ASSERT_TRUE(tj["tuned"].contains(std::string(t))) << t;
    EXPECT_EQ(tj["tuned"][std::string(t)]["convergence"], (*presets::tuned_document(t))["convergence"]);
  }
}

TEST(Tuning, EveryTunedParameterIsInTheSchema) {
  for (const char* t : {"pid_dob", "asmc", "olnn_smc"}) {
    const auto* info = find_controller(t);
    for (const auto& d : tuning_space(t)) {
      const auto i = find_param(info->schema, d.name);
      ASSERT_TRUE(i) << d.name;
      EXPECT_TRUE(param_in_range(info->schema[*i], d.lo)) << d.name;
      EXPECT_TRUE(param_in_range(info->schema[*i], d.hi)) << d.name;
    }
  }
  EXPECT_TRUE(tuning_space("open_loop").empty());
}

TEST(Presets, CommittedTunedPresetsAreEmbeddedAndValid) {
  for (const char* t : {"pid_dob", "asmc", "olnn_smc"}) {
    const auto p = presets::tuned_params(t);
    ASSERT_TRUE(p) << t;
    const auto* doc = presets::tuned_document(t);
    EXPECT_EQ((*doc)["type"], t);
    // The fair rule: the same evaluations per tuned dimension (not the same total).
    EXPECT_EQ((*doc)["convergence"]["budget_per_dim"], (*presets::tuned_document("pid_dob"))["convergence"]["budget_per_dim"]);
    const auto js = presets::presets_json(t);
    EXPECT_TRUE(js.contains("paper") && js.contains("tuned"));
  }
}

}  // namespace
}  // namespace pealab

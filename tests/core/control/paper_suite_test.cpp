// The paper suite: job list, identification summary, and the claims' verdicts on made-up results.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <map>

#include "experiment/paper_suite.hpp"

namespace pealab {
namespace {

const Gains kPaperOnly[] = {Gains::kPaper};

TEST(PaperSuite, JobsCoverTheTableTheOtherStagesAndTheIdentification) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  // Nominal: open loop + 3 controllers + 2 baselines with feedforward, 5 scenarios each; the 5
  // compared columns on 2 other stages; their loop probes on 3 stages; 2 identification runs.
  ASSERT_EQ(jobs.size(), 6u * 5 + 5u * 5 * 2 + 5u * 3 + 2);
  std::map<std::string, int> per_variant;
  for (const auto& j : jobs) {
    ++per_variant[j.variant];
    EXPECT_EQ(j.gains, Gains::kPaper);
    if (j.variant != kIdentification) {
      EXPECT_EQ(j.config.controller.type, j.controller);
      EXPECT_EQ(j.config.scenario, j.scenario);
      const auto* info = find_controller(j.controller);
      if (const auto ff = find_param(info->schema, "feedforward"))
        EXPECT_EQ(j.config.controller.params[*ff] > 0.0, j.feedforward) << j.controller;  // Table 1 + model inverse
      else
        EXPECT_FALSE(j.feedforward);
      EXPECT_EQ(j.config.excitation.enabled(), j.scenario == "loop_probe");
    } else {
      EXPECT_EQ(j.config.controller.type, "open_loop");  // harmonic drive, sliding mode off
      EXPECT_EQ(j.learner_params.size(), find_controller("olnn_smc")->schema.size());
    }
    if (j.variant == kPerturbed) {
      const auto p = j.config.backend.plant, d = PeaStage::default_params();
      EXPECT_DOUBLE_EQ(p[PeaStage::kB], 1.2 * d[PeaStage::kB]);
      EXPECT_DOUBLE_EQ(p[PeaStage::kK], 1.1 * d[PeaStage::kK]);
      EXPECT_DOUBLE_EQ(p[PeaStage::kA], 0.9 * d[PeaStage::kA]);
      EXPECT_DOUBLE_EQ(p[PeaStage::kBwA], 1.5 * d[PeaStage::kBwA]);
      EXPECT_EQ(j.config.backend.noise_std, 0.0);
    }
    if (j.variant == kRealistic) {
      BackendConfig r;
      apply_stage_variant(r, kRealistic);
      EXPECT_EQ(j.config.backend.plant, perturbed_plant());
      EXPECT_EQ(j.config.backend.noise_std, r.noise_std);
      EXPECT_EQ(j.config.backend.delay_samples, 1);
      EXPECT_EQ(j.config.backend.resonance.freq_hz, r.resonance.freq_hz);
    }
    EXPECT_EQ(job_stage(j.variant), j.variant == kIdentification ? kNominal : std::string_view(j.variant));
  }
  EXPECT_EQ(per_variant["nominal"], 30 + 5);
  EXPECT_EQ(per_variant["perturbed"], 25 + 5);
  EXPECT_EQ(per_variant["realistic"], 25 + 5);
  EXPECT_EQ(per_variant["identification"], 2);
}

TEST(PaperSuite, WindowsComeFromTheScenario) {
  const auto sine = suite_windows("sine_0.1hz");
  ASSERT_EQ(sine.size(), 1u);
  EXPECT_EQ(sine[0].id, "steady");
  EXPECT_DOUBLE_EQ(sine[0].from, 20.0);
  EXPECT_DOUBLE_EQ(sine[0].to, 30.0);
  const auto hyb = suite_windows(kHybridId);
  ASSERT_EQ(hyb.size(), 2u);
  EXPECT_EQ(hyb[0].id, kWholeWindow);
  EXPECT_DOUBLE_EQ(hyb[0].from, 0.0);
  EXPECT_DOUBLE_EQ(hyb[0].to, 5.0);
  EXPECT_EQ(hyb[1].id, kAfterStepWindow);
  EXPECT_DOUBLE_EQ(hyb[1].from, 2.5);
  EXPECT_DOUBLE_EQ(hyb[1].to, 5.0);
  EXPECT_NE(hyb[1].label.find("2.5-5 s"), std::string::npos) << hyb[1].label;
  EXPECT_EQ(suite_windows("ident_1hz").at(0).id, "last_second");
  EXPECT_TRUE(suite_windows("nope").empty());
}

TEST(PaperSuite, HybridJobReportsTheWindowAfterTheStep) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  for (const auto& j : jobs) {
    if (j.scenario != kHybridId || j.controller != "open_loop") continue;
    Experiment exp(j.config);
    exp.run();
    const auto r = summarize_suite_job(j, exp);
    const Metrics after = exp.metrics(2.5, 5.0), whole = exp.metrics();
    EXPECT_DOUBLE_EQ(*r.final_value("after_step_e_max"), after.e_max);
    EXPECT_DOUBLE_EQ(*r.final_value("after_step_e_rms"), after.e_rms);
    EXPECT_EQ(*r.final_value("after_step_samples"), static_cast<double>(after.samples));
    EXPECT_EQ(after.samples, 12500u);  // 2.5 s at 5 kHz
    EXPECT_NE(after.e_rms, whole.e_rms);
    const SuiteJob one[] = {j};
    const SuiteJobResult res[] = {r};
    const auto rep = evaluate_paper_suite(one, res);
    ASSERT_EQ(rep.rows.size(), 2u);
    EXPECT_EQ(rep.rows[0].window.id, kWholeWindow);
    EXPECT_DOUBLE_EQ(rep.rows[0].metrics.e_max, whole.e_max);
    EXPECT_EQ(rep.rows[1].window.id, kAfterStepWindow);
    EXPECT_DOUBLE_EQ(rep.rows[1].metrics.e_max, after.e_max);
    EXPECT_EQ(rep.rows[1].metrics.samples, after.samples);
    for (const auto& row : rep.rows) {
      EXPECT_EQ(row.job, 0u);
      EXPECT_EQ(row.stage, kNominal);
    }
    return;
  }
  FAIL() << "no open-loop hybrid job";
}

TEST(PaperSuite, TunedGainsNeedAPreset) {
  const Gains tuned[] = {Gains::kTuned};
  EXPECT_THROW(paper_suite_jobs(tuned, {}), std::invalid_argument);
  const auto jobs = paper_suite_jobs(tuned, [](std::string_view t, std::string_view, bool ff) -> std::optional<std::vector<double>> {
    if (ff) return std::nullopt;  // no feedforward presets: those columns are left out
    auto p = default_params(*find_controller(t));
    p[0] *= 1.01;
    return p;
  });
  for (const auto& j : jobs) {
    EXPECT_FALSE(j.feedforward);
    if (j.controller != "pid_dob" || j.variant != kNominal) continue;
    EXPECT_DOUBLE_EQ(j.config.controller.params[0], 0.644 * 1.01);
  }
  // Identification runs on the gain set's own stage.
  const Gains real[] = {Gains::kTunedRealistic};
  const auto rj = paper_suite_jobs(real, [](std::string_view t, std::string_view, bool) -> std::optional<std::vector<double>> {
    return default_params(*find_controller(t));
  });
  for (const auto& j : rj)
    if (j.variant == kIdentification) EXPECT_EQ(j.config.backend.delay_samples, 1) << "realistic stage";
}

// pealab's controllers join a tuned gain set where it has their preset, on every stage, and never
// the paper gains (they have no Table 1).
TEST(PaperSuite, PealabControllersJoinTunedSetsWithAPreset) {
  auto lookup = [](bool sta) {
    return TunedParamsLookup([sta](std::string_view t, std::string_view stage, bool ff) -> std::optional<std::vector<double>> {
      if (stage != "realistic" || t == "olnn_smc_v" || (t == "olnn_sta" && !sta) || ff) return std::nullopt;
      return default_params(*find_controller(t));
    });
  };
  auto count = [](const std::vector<SuiteJob>& jobs, Gains g, std::string_view type) {
    return std::count_if(jobs.begin(), jobs.end(), [&](const SuiteJob& j) { return j.gains == g && j.controller == type; });
  };
  const Gains sets[] = {Gains::kPaper, Gains::kTunedRealistic};
  const auto without = paper_suite_jobs(sets, lookup(false));
  const auto with_sta = paper_suite_jobs(sets, lookup(true));
  EXPECT_EQ(count(without, Gains::kTunedRealistic, "olnn_sta"), 0);
  EXPECT_EQ(count(with_sta, Gains::kPaper, "olnn_sta"), 0);
  const auto n = count(with_sta, Gains::kTunedRealistic, "olnn_sta");
  EXPECT_GT(n, 0);
  EXPECT_EQ(n, count(with_sta, Gains::kTunedRealistic, "asmc"));  // the same scenarios, stages and probes
  EXPECT_EQ(with_sta.size(), without.size() + static_cast<std::size_t>(n));
  for (const auto& j : with_sta)
    if (j.controller == "olnn_sta") EXPECT_EQ(j.config.controller.type, "olnn_sta");
}

TEST(PaperSuite, IdentificationJobReportsCHat) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  for (const auto& j : jobs) {
    if (j.variant != kIdentification) continue;
    const auto r = run_suite_job(j);
    EXPECT_EQ(r.status, RunStatus::kCompleted);
    for (const char* k : {"c_hat_ratio", "u_hat_fit", "pe_c"}) EXPECT_TRUE(r.final_value(k)) << k;
    EXPECT_EQ(*r.final_value("nn_finite"), 1.0);
    EXPECT_GE(*r.final_value("pe_c"), 0.0);
    EXPECT_LE(*r.final_value("pe_c"), 1.0);
    if (j.scenario == "ident_1+20hz") {
      EXPECT_GT(*r.final_value("pe_c"), 0.5);
    }
  }
}

// Made-up results: OLNN-SMC 10x better than the better baseline everywhere; the feedforward
// baselines a little better than without; every loop at Ms 3 dB.
std::vector<SuiteJobResult> fake(const std::vector<SuiteJob>& jobs, double olnn_factor) {
  std::vector<SuiteJobResult> res;
  for (const auto& j : jobs) {
    SuiteJobResult r;
    const double base = (j.controller == "pid_dob" ? 0.03 : j.controller == "asmc" ? 0.02 : 0.1) * (j.feedforward ? 0.8 : 1.0);
    const double v = j.controller == "olnn_smc" ? 0.016 * olnn_factor : base;
    r.metrics.e_rms = v;
    r.metrics.e_max = 1.5 * v;
    r.metrics.e_rl = 100 * 1.5 * v / 2.0;
    if (j.variant == kIdentification) r.finals = {{"c_hat_ratio", 1.1}, {"u_hat_fit", 0.01}};
    if (j.scenario == kHybridId) r.finals = {{"after_step_e_max", 1.5 * v}, {"after_step_e_rms", v}};
    if (j.scenario == "loop_probe") r.finals = {{"margin_ms_db", 3.0}};
    res.push_back(r);
  }
  return res;
}

std::map<std::string, bool> verdicts(const SuiteReport& rep) {
  std::map<std::string, bool> m;
  for (const auto& c : rep.claims) m[c.id] = c.holds;
  return m;
}

TEST(PaperSuite, ClaimsHoldWhenTheNumbersSaySo) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  const auto rep = evaluate_paper_suite(jobs, fake(jobs, 0.1));
  std::size_t hybrid = 0;
  for (const auto& j : jobs) hybrid += j.scenario == kHybridId;
  EXPECT_EQ(hybrid, 6u + 5u + 5u);
  ASSERT_EQ(rep.rows.size(), jobs.size() + hybrid);  // a second row per hybrid job
  ASSERT_EQ(rep.claims.size(), 7u);
  for (const auto& c : rep.claims) {
    EXPECT_TRUE(c.holds) << c.id << ": " << c.evidence;
    EXPECT_FALSE(c.evidence.empty());
  }
  // The paper's four claims, then pealab's robustness checks on the perturbed and realistic
  // stages and the Ms limit; each names its stage.
  const char* ids[] = {"erl_below_5pct", "erms_83p5pct_below", "smallest_emax_hybrid", "c_hat_near_m_over_a",
                       "ranking_robust", "ranking_realistic", "ms_within_limit"};
  const char* stages[] = {"nominal", "nominal", "nominal", "nominal", "perturbed", "realistic", "nominal"};
  for (std::size_t i = 0; i < 7; ++i) {
    EXPECT_EQ(rep.claims[i].id, ids[i]);
    EXPECT_EQ(rep.claims[i].variant, stages[i]) << ids[i];
    EXPECT_EQ(rep.claims[i].origin, i < 4 ? ClaimOrigin::kPaper : ClaimOrigin::kPealab) << ids[i];
  }
  // Claim 2 is judged against the best baseline with its feedforward, and says so.
  EXPECT_NE(rep.claims[1].evidence.find("vs ASMC + FF"), std::string::npos) << rep.claims[1].evidence;
  EXPECT_NE(rep.claims[1].evidence.find("without feedforward: ASMC"), std::string::npos) << rep.claims[1].evidence;
  EXPECT_NE(rep.claims[4].text.find("not a claim of the paper"), std::string::npos);
  EXPECT_NE(rep.claims[5].text.find("realistic"), std::string::npos);
}

TEST(PaperSuite, HybridClaimIsJudgedAfterTheStep) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  auto res = fake(jobs, 0.1);
  // OLNN-SMC's start-up makes its whole-run e_max the largest; after the step it is the smallest.
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "olnn_smc" && jobs[i].scenario == kHybridId) res[i].metrics.e_max = 1.0;
  auto rep = evaluate_paper_suite(jobs, res);
  EXPECT_TRUE(verdicts(rep)["smallest_emax_hybrid"]);
  const auto& c = rep.claims[2];
  EXPECT_NE(c.evidence.find("after the step, 2.5-5 s: "), std::string::npos) << c.evidence;
  EXPECT_NE(c.evidence.find("whole run, 0-5 s: "), std::string::npos) << c.evidence;
  EXPECT_NE(c.evidence.find("1000.00 nm"), std::string::npos) << c.evidence;  // the whole run, beside
  // And the other way round: fine over the whole run, the largest after the step.
  res = fake(jobs, 0.1);
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "olnn_smc" && jobs[i].scenario == kHybridId) res[i].finals[0].second = 1.0;
  EXPECT_FALSE(verdicts(evaluate_paper_suite(jobs, res))["smallest_emax_hybrid"]);
}

TEST(PaperSuite, ClaimsFailWhenTheNumbersDoNot) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  auto res = fake(jobs, 0.5);  // only 50 % below: claim 2 fails, claims 1 and 3 still hold
  auto v = verdicts(evaluate_paper_suite(jobs, res));
  EXPECT_TRUE(v["erl_below_5pct"]);
  EXPECT_FALSE(v["erms_83p5pct_below"]);
  EXPECT_TRUE(v["smallest_emax_hybrid"]);
  // OLNN-SMC diverges at 10 Hz; c_hat off by 50 %; ASMC overtakes PID+DOB on the perturbed stage.
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (jobs[i].controller == "olnn_smc" && jobs[i].scenario == "sine_10hz" && jobs[i].variant == kNominal)
      res[i].status = RunStatus::kDiverged;
    if (jobs[i].variant == kIdentification) res[i].finals = {{"c_hat_ratio", 1.5}};
    if (jobs[i].controller == "pid_dob" && jobs[i].variant == kPerturbed) res[i].metrics.e_rms = 0.001;
  }
  v = verdicts(evaluate_paper_suite(jobs, res));
  EXPECT_FALSE(v["erl_below_5pct"]);
  EXPECT_FALSE(v["c_hat_near_m_over_a"]);
  EXPECT_FALSE(v["ranking_robust"]);
  // Each stage is its own check: PID+DOB better on the perturbed stage only breaks that one.
  res = fake(jobs, 0.1);
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "pid_dob" && jobs[i].variant == kPerturbed) res[i].metrics.e_rms = 0.001;
  v = verdicts(evaluate_paper_suite(jobs, res));
  EXPECT_FALSE(v["ranking_robust"]);
  EXPECT_TRUE(v["ranking_realistic"]);
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "olnn_smc" && jobs[i].variant == kRealistic && jobs[i].scenario == kHybridId)
      res[i].finals[0].second = 10.0;  // after the step: now the worst on the realistic stage
  EXPECT_FALSE(verdicts(evaluate_paper_suite(jobs, res))["ranking_realistic"]);
}

// Against the feedforward baselines: OLNN-SMC 86 % below ASMC but only 82.5 % below ASMC + FF
// (0.0035 vs 0.016 and 0.02): the headline holds against the paper's baselines, not the best one.
TEST(PaperSuite, PercentBelowIsAgainstTheBestBaselineWithFeedforward) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  auto res = fake(jobs, 1.0);
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "olnn_smc") res[i].metrics.e_rms = 0.0028;  // 86 % below 0.02, 82.5 % below 0.016
  const auto rep = evaluate_paper_suite(jobs, res);
  EXPECT_FALSE(verdicts(rep)["erms_83p5pct_below"]);
  // Without the feedforward rows the same numbers pass: the check is what makes the difference.
  std::vector<SuiteJob> no_ff;
  std::vector<SuiteJobResult> no_ff_res;
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (!jobs[i].feedforward) {
      no_ff.push_back(jobs[i]);
      no_ff_res.push_back(res[i]);
    }
  EXPECT_TRUE(verdicts(evaluate_paper_suite(no_ff, no_ff_res))["erms_83p5pct_below"]);
}

// A row that sat at a DAC rail for more than 1 % of its window carries its diagnostics, is
// marked saturated and is never the best baseline nor ranked above an unsaturated row.
TEST(PaperSuite, SaturatedRowsAreMarkedAndNeverBest) {
  const auto jobs = paper_suite_jobs(kPaperOnly, {});
  auto res = fake(jobs, 1.0);
  for (std::size_t i = 0; i < jobs.size(); ++i)
    if (jobs[i].controller == "asmc") {
      res[i].metrics.e_rms = 1e-4;  // the lowest of all, but on the rail
      res[i].finals.emplace_back("diag_dac_rail_fraction", 0.3);
      res[i].finals.emplace_back("diag_samples", 5000.0);
    }
  const auto rep = evaluate_paper_suite(jobs, res);
  for (const auto& r : rep.rows) {
    if (r.controller != "asmc" || r.scenario == kHybridId) continue;
    EXPECT_TRUE(r.saturated());
    EXPECT_EQ(r.diagnostics.warnings, std::vector<std::string>{"saturated"});
  }
  for (const auto& c : rep.claims)
    if (c.id == "erms_83p5pct_below") {
      EXPECT_EQ(c.evidence.find("vs ASMC "), std::string::npos) << c.evidence;  // PID+DOB + FF is the best now
      EXPECT_NE(c.evidence.find("vs PID+DOB + FF"), std::string::npos) << c.evidence;
    }
}

// The tuned_realistic claims are judged on the realistic stage; pealab's controllers get their
// own check against the best baseline, feedforward included.
TEST(PaperSuite, RealisticGainsAreJudgedOnTheRealisticStage) {
  const Gains real[] = {Gains::kTunedRealistic};
  const auto jobs = paper_suite_jobs(real, [](std::string_view t, std::string_view, bool) -> std::optional<std::vector<double>> {
    return default_params(*find_controller(t));
  });
  auto res = fake(jobs, 0.1);
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    if (jobs[i].controller == "olnn_sta") res[i].metrics.e_rms = res[i].metrics.e_max = 0.001;
    if (jobs[i].scenario == kHybridId && jobs[i].controller == "olnn_sta") res[i].finals = {{"after_step_e_max", 0.001}};
    // OLNN-SMC's e_RL above 5 % on the nominal stage only: claim 1 still holds (realistic).
    if (jobs[i].controller == "olnn_smc" && jobs[i].variant == kNominal) res[i].metrics.e_rl = 9.0;
  }
  const auto rep = evaluate_paper_suite(jobs, res);
  auto v = verdicts(rep);
  EXPECT_TRUE(v["erl_below_5pct"]);
  EXPECT_TRUE(v["below_best_baseline_olnn_sta"]);
  EXPECT_FALSE(v["below_best_baseline_olnn_smc_v"]);  // fake: 0.1 um, above every baseline
  for (const auto& c : rep.claims) {
    if (c.id.rfind("ranking_", 0) == 0) EXPECT_NE(c.variant, "realistic") << c.id;
    else EXPECT_EQ(c.variant, "realistic") << c.id;
  }
  EXPECT_TRUE(v.count("ranking_nominal") && v.count("ranking_robust"));
}

TEST(PaperSuite, PaperTable2) {
  EXPECT_DOUBLE_EQ(paper_table2("olnn_smc", "sine_10hz")->e_rms, 0.0074);
  EXPECT_DOUBLE_EQ(paper_table2("pid_dob", "hybrid_2+5hz")->e_max, 0.4277);
  EXPECT_FALSE(paper_table2("open_loop", "hybrid_2+5hz"));
}

}  // namespace
}  // namespace pealab

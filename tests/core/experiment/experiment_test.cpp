#include "experiment/experiment.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "experiment/paper_scenarios.hpp"

namespace pealab {
namespace {

ExperimentConfig short_sine(double noise = 0.0, std::uint64_t seed = 1) {
  ExperimentConfig c;
  c.duration = 0.5;
  c.settle = 0.1;
  c.reference.frequency = 5.0;
  c.backend.noise_std = noise;
  c.seed = seed;
  return c;
}

bool same_bits(const TraceRecorder& a, const TraceRecorder& b) {
  if (a.size() != b.size() || a.channels() != b.channels()) return false;
  for (std::size_t i = 0; i < a.channels().size(); ++i)
    if (std::memcmp(a.channel(i).data(), b.channel(i).data(), a.size() * sizeof(double)) != 0) return false;
  return true;
}

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

void expect_same_figures(const Experiment& traced, const Experiment& online, const std::string& what) {
  const Metrics a = traced.metrics(), b = online.metrics();
  EXPECT_EQ(a.samples, b.samples) << what;
  for (auto f : {&Metrics::e_rl, &Metrics::e_rms, &Metrics::e_max, &Metrics::u_rms, &Metrics::du_max, &Metrics::stroke,
                 &Metrics::e_rms_true, &Metrics::e_max_true, &Metrics::e_rl_true, &Metrics::e_max_run,
                 &Metrics::e_rms_transient, &Metrics::settling_time})
    EXPECT_TRUE(same_bits(a.*f, b.*f)) << what << ": " << a.*f << " vs " << b.*f;
  const RunDiagnostics da = traced.diagnostics(), db = online.diagnostics();
  EXPECT_EQ(da.samples, db.samples) << what;
  for (auto f : {&RunDiagnostics::dac_rail_fraction, &RunDiagnostics::chatter_fraction, &RunDiagnostics::chatter_threshold,
                 &RunDiagnostics::du_max, &RunDiagnostics::adc_range_fraction})
    EXPECT_TRUE(same_bits(da.*f, db.*f)) << what << ": " << da.*f << " vs " << db.*f;
  EXPECT_EQ(da.warnings, db.warnings) << what;
}

// Study points run without a trace (issue 11): their on-line metrics and diagnostics must be the
// traced run's, bit for bit, for every controller, with noise, a window, chunked stepping and a
// run that diverges (metrics over the samples it had).
TEST(Experiment, MetricsOnlyRunEqualsTheTracedRunBitForBit) {
  for (const Scenario& s : paper_scenarios())
    for (const char* type : {"open_loop", "pid_dob", "asmc", "olnn_smc"}) {
      auto cfg = s.config;
      cfg.controller.type = type;
      cfg.backend.noise_std = 0.003;
      cfg.seed = 7;
      Experiment traced(cfg), online(cfg, Recording::kMetricsOnly);
      EXPECT_EQ(traced.run(), online.run()) << s.id << " " << type;
      EXPECT_EQ(traced.steps_done(), online.steps_done());
      EXPECT_EQ(online.trace().size(), 0u);  // nothing recorded
      EXPECT_GT(online.metrics().samples, 0u) << s.id;
      expect_same_figures(traced, online, s.id + " " + type);
    }
  auto cfg = short_sine(0.002, 3);
  cfg.controller.type = "olnn_smc";
  cfg.metrics = {0.1, 0.35};
  Experiment traced(cfg), online(cfg, Recording::kMetricsOnly);
  traced.run();
  while (online.advance(777) == RunStatus::kRunning) {}
  expect_same_figures(traced, online, "olnn_smc, window [0.1, 0.35), chunks of 777");
  auto bad = short_sine();
  bad.limits.max_abs_x = 5.5;  // the sine passes 5.5 um: the run diverges part way
  Experiment traced_bad(bad), online_bad(bad, Recording::kMetricsOnly);
  EXPECT_EQ(traced_bad.run(), RunStatus::kDiverged);
  EXPECT_EQ(online_bad.run(), RunStatus::kDiverged);
  EXPECT_EQ(traced_bad.steps_done(), online_bad.steps_done());
  expect_same_figures(traced_bad, online_bad, "diverged");
}

TEST(Experiment, RecordsEverySampleFromMinusSettle) {
  Experiment e(short_sine());
  EXPECT_EQ(e.run(), RunStatus::kCompleted);
  EXPECT_EQ(e.steps_done(), 3000);
  const auto& tr = e.trace();
  ASSERT_EQ(tr.size(), 3000u);
  EXPECT_EQ(tr.channels()[0], "t");
  EXPECT_NEAR(tr.channel("t").front(), -0.1, 1e-15);
  EXPECT_NEAR(tr.channel("t").back(), 0.5 - 2e-4, 1e-12);
  for (const char* ch : {"xd", "x", "x_true", "u", "e", "d"}) EXPECT_EQ(tr.channel(ch).size(), 3000u) << ch;
  // e is measured x minus xd, sample by sample.
  const auto x = tr.channel("x"), xd = tr.channel("xd"), err = tr.channel("e");
  for (std::size_t k = 0; k < tr.size(); k += 97) EXPECT_DOUBLE_EQ(err[k], x[k] - xd[k]);
}

TEST(Experiment, StartsAtRestOnTheReference) {
  Experiment e(short_sine());
  e.advance(1);
  // x = dp DAC(xd k/a): within one DAC step times dp of xd = 3 um, then the ADC.
  EXPECT_NEAR(e.trace().channel("x_true")[0], 3.0, 1.06 * 10.0 / 65535.0);
  EXPECT_NEAR(e.trace().channel("x")[0], 3.0, 1.06 * 10.0 / 65535.0 + 20.0 / 65535.0);
}

TEST(Experiment, SameSeedSameTraceBitForBit) {
  Experiment a(short_sine(0.01, 7)), b(short_sine(0.01, 7));
  a.run();
  b.run();
  EXPECT_TRUE(same_bits(a.trace(), b.trace()));
}

TEST(Experiment, AnotherSeedWithNoiseDiffers) {
  Experiment a(short_sine(0.01, 7)), b(short_sine(0.01, 8));
  a.run();
  b.run();
  EXPECT_FALSE(same_bits(a.trace(), b.trace()));
  // Without noise the seed does not matter.
  Experiment c(short_sine(0.0, 7)), d(short_sine(0.0, 8));
  c.run();
  d.run();
  EXPECT_TRUE(same_bits(c.trace(), d.trace()));
}

TEST(Experiment, ChunkedAdvanceEqualsOneRun) {
  Experiment a(short_sine(0.01, 3)), b(short_sine(0.01, 3));
  a.run();
  while (b.advance(17) == RunStatus::kRunning) {}
  EXPECT_EQ(b.status(), RunStatus::kCompleted);
  EXPECT_TRUE(same_bits(a.trace(), b.trace()));
}

TEST(Experiment, HugeCommandEndsTheRunAsDiverged) {
  auto c = short_sine();
  c.reference.offset = 1e5;  // open loop asks for ~1e5 V
  Experiment e(c);
  EXPECT_EQ(e.run(), RunStatus::kDiverged);
  EXPECT_NE(std::string(e.divergence_reason()).find("max_abs_u_cmd"), std::string::npos);
  EXPECT_EQ(e.steps_done(), 0);  // the bad command never reached the DAC
}

TEST(Experiment, PositionBeyondLimitEndsTheRunAsDiverged) {
  auto c = short_sine();
  c.limits.max_abs_x = 6.0;  // the sine goes to 7 um
  Experiment e(c);
  EXPECT_EQ(e.run(), RunStatus::kDiverged);
  EXPECT_NE(std::string(e.divergence_reason()).find("max_abs_x"), std::string::npos);
  EXPECT_GT(e.steps_done(), 0);
  EXPECT_LT(e.steps_done(), e.total_steps());
  EXPECT_EQ(e.trace().size(), static_cast<std::size_t>(e.steps_done()));
}

TEST(Experiment, StopKeepsTheSamplesSoFar) {
  Experiment e(short_sine());
  e.advance(100);
  e.stop();
  EXPECT_EQ(e.status(), RunStatus::kStopped);
  EXPECT_EQ(e.advance(100), RunStatus::kStopped);
  EXPECT_EQ(e.trace().size(), 100u);
}

TEST(Experiment, StepDisturbanceStartsOnItsSampleDespiteRounding) {
  auto c = short_sine();
  c.disturbances = {{DisturbanceConfig::Type::kStep, 0.0098, 1.0}};  // 49 x 0.0002 < 0.0098 in doubles
  Experiment e(c);
  e.run();
  const auto d = e.trace().channel("d");
  const auto k0 = static_cast<std::size_t>(c.settle_steps());
  EXPECT_EQ(d[k0 + 48], 0.0);
  EXPECT_EQ(d[k0 + 49], 1.0);
}

TEST(Experiment, StepDisturbanceIsRecordedAndMovesTheStage) {
  auto c = short_sine();
  c.reference.amplitude = 0.0;  // constant 5 um
  c.disturbances = {{DisturbanceConfig::Type::kStep, 0.2, 1.0}, {DisturbanceConfig::Type::kStep, 0.3, 0.5}};
  Experiment e(c);
  e.run();
  const auto t = e.trace().channel("t"), d = e.trace().channel("d"), x = e.trace().channel("x_true");
  for (std::size_t k = 0; k < t.size(); ++k) {
    const double expect = (t[k] >= 0.2 ? 1.0 : 0.0) + (t[k] >= 0.3 ? 0.5 : 0.0);
    ASSERT_EQ(d[k], expect) << "t=" << t[k];
  }
  EXPECT_NEAR(x.back() - x[t.size() / 2 - 1000], 1.5, 0.1);  // open loop: the input step passes through
}

}  // namespace
}  // namespace pealab

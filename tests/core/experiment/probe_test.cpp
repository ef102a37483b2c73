// The loop probe in the step loop: channel exc, where it is injected (u: into the applied input,
// ahead of a command delay; y: into what the controller sees, not into the recorded x), off during
// the settle, counter-based noise, and the metrics-only analysis equal to the traced one.
#include "experiment/probe.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "experiment/experiment.hpp"
#include "experiment/loop_probe.hpp"

namespace pealab {
namespace {

ExperimentConfig held(ExcitationConfig::At at, int delay = 0) {
  ExperimentConfig c = loop_probe_config();
  c.settle = 0.2;
  c.backend.quantize = false;
  c.backend.delay_samples = delay;
  c.excitation.at = at;
  return c;
}

TEST(Probe, AtUTheAppliedInputCarriesExactlyTheRecordedProbe) {
  for (int delay : {0, 1, 3}) {
    auto c = held(ExcitationConfig::At::kU, delay);  // open loop: the command is the held voltage
    Experiment e(c);
    ASSERT_EQ(e.run(), RunStatus::kCompleted);
    const auto t = e.trace().channel("t"), u = e.trace().channel("u"), exc = e.trace().channel(Experiment::kProbeChannel);
    ASSERT_EQ(exc.size(), t.size());
    const double hold = u[0];
    double peak = 0.0;
    for (std::size_t i = 0; i < t.size(); ++i) {
      if (t[i] < 0.0) EXPECT_EQ(exc[i], 0.0) << "the probe is off during the settle";
      EXPECT_NEAR(u[i] - hold, exc[i], 1e-12) << "delay " << delay << ", t = " << t[i];
      peak = std::max(peak, std::abs(exc[i]));
    }
    EXPECT_GT(peak, 0.02);  // 20 mV rms
    EXPECT_LT(peak, 0.12);  // Schroeder's phases: a low crest factor
  }
}

TEST(Probe, AtYTheControllerSeesItButTheRecordedXIsTheSensor) {
  auto c = held(ExcitationConfig::At::kY);
  for (auto& tone : c.excitation.signal.tones) tone.amplitude *= 0.1;
  c.controller.type = "pid_dob";
  Experiment probed(c);
  ASSERT_EQ(probed.run(), RunStatus::kCompleted);
  auto quiet = c;
  quiet.excitation = {};
  Experiment still(quiet);
  ASSERT_EQ(still.run(), RunStatus::kCompleted);
  EXPECT_TRUE(still.trace().channel(Experiment::kProbeChannel).empty());
  const auto& tr = probed.trace();
  const auto x = tr.channel("x"), xd = tr.channel("xd"), e = tr.channel("e"), u = tr.channel("u");
  for (std::size_t i = 0; i < x.size(); ++i) EXPECT_EQ(e[i], x[i] - xd[i]);  // e is the sensor's error
  // The loop reacted: the command moves with the probe (it would not if the probe were not seen).
  double du = 0.0;
  for (std::size_t i = 0; i < u.size(); ++i) du = std::max(du, std::abs(u[i] - still.trace().channel("u")[i]));
  EXPECT_GT(du, 1e-4);
}

TEST(Probe, NoiseIsCounterBasedAndHasItsStd) {
  ExcitationConfig ec;
  ec.at = ExcitationConfig::At::kU;
  ec.noise = true;
  ec.noise_std = 0.01;
  const Excitation a(ec, 2e-4, 5), b(ec, 2e-4, 5), other(ec, 2e-4, 6);
  double s2 = 0.0;
  const int n = 200000;
  for (int k = 0; k < n; ++k) {
    EXPECT_EQ(a.at_sample(k), b.at_sample(k));
    s2 += a.at_sample(k) * a.at_sample(k);
  }
  EXPECT_NEAR(std::sqrt(s2 / n), 0.01, 2e-4);
  EXPECT_EQ(a.at_sample(-1), 0.0);
  EXPECT_NE(a.at_sample(10), other.at_sample(10));
  EXPECT_EQ(a.at_sample(12345), a.at_sample(12345));  // any order, any number of times
}

TEST(Probe, MetricsOnlyAnalysisEqualsTheTracedOne) {
  auto c = held(ExcitationConfig::At::kU);
  c.backend.quantize = true;
  c.backend.noise_std = 0.0015;
  c.controller.type = "pid_dob";
  Experiment traced(c), online(c, Recording::kMetricsOnly);
  ASSERT_EQ(traced.run(), RunStatus::kCompleted);
  ASSERT_EQ(online.run(), RunStatus::kCompleted);
  const auto a = traced.loop_response(), b = online.loop_response();
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->loop.s.h.size(), b->loop.s.h.size());
  for (std::size_t i = 0; i < a->loop.s.h.size(); ++i) {
    EXPECT_EQ(a->loop.s.h[i], b->loop.s.h[i]);
    EXPECT_EQ(a->loop.third.h[i], b->loop.third.h[i]);
  }
  EXPECT_EQ(std::memcmp(&a->loop.margins.ms_db, &b->loop.margins.ms_db, sizeof(double)), 0);
  EXPECT_EQ(probe_ms_db(traced), a->loop.margins.ms_db);
}

TEST(Probe, DeclaredPeriodAndWindow) {
  const auto c = loop_probe_config();
  EXPECT_EQ(c.excitation.period_samples(c.dt), 1000);
  EXPECT_EQ(c.excitation.signal.tones.size(), 480u);
  Experiment e(c);
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  const auto a = e.loop_response();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->window.periods, 10u);
  EXPECT_EQ(a->window.samples, 10000u);
  EXPECT_NEAR(a->window.from, 0.2, 1e-9);
  // A window shorter than a period: a clear error, not an empty answer.
  auto shorter = c;
  shorter.metrics = {0.2, 0.3};
  Experiment s(shorter);
  s.run();
  EXPECT_THROW(s.loop_response(), std::invalid_argument);
  EXPECT_EQ(probe_ms_db(s), INFINITY);
  ExperimentConfig none;
  Experiment n(none);
  EXPECT_FALSE(n.loop_response());
}

}  // namespace
}  // namespace pealab

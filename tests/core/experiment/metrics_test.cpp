#include "experiment/metrics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

namespace pealab {
namespace {

TEST(Metrics, HandComputedSignals) {
  const std::vector<double> t{-0.1, 0.0, 0.1, 0.2, 0.3};
  const std::vector<double> xd{5.0, 3.0, 5.0, 7.0, 5.0};  // range 3..7: A = 2
  const std::vector<double> x{9.0, 3.1, 4.8, 7.0, 5.3};   // e = 0.1, -0.2, 0, 0.3 (first excluded)
  const std::vector<double> u{0.0, 1.0, 2.0, 4.0, 3.0};
  const Metrics m = compute_metrics(t, xd, x, u, 0.0, 1.0);
  EXPECT_EQ(m.samples, 4u);
  EXPECT_NEAR(m.e_max, 0.3, 1e-12);
  EXPECT_NEAR(m.e_rms, std::sqrt((0.01 + 0.04 + 0.0 + 0.09) / 4.0), 1e-12);
  EXPECT_NEAR(m.stroke, 2.0, 1e-12);
  EXPECT_NEAR(m.e_rl, 100.0 * 0.3 / 2.0, 1e-10);
  EXPECT_NEAR(m.u_rms, std::sqrt((1.0 + 4.0 + 16.0 + 9.0) / 4.0), 1e-12);
  EXPECT_NEAR(m.du_max, 2.0, 1e-12);
}

TEST(Metrics, WindowIsHalfOpen) {
  const std::vector<double> t{0.0, 1.0, 2.0};
  const std::vector<double> xd{0.0, 0.0, 0.0}, x{1.0, 2.0, 3.0}, u{0.0, 0.0, 0.0};
  const Metrics m = compute_metrics(t, xd, x, u, 1.0, 2.0);
  EXPECT_EQ(m.samples, 1u);
  EXPECT_EQ(m.e_max, 2.0);
  EXPECT_TRUE(std::isnan(m.e_rl));  // constant reference: no stroke
}

TEST(Metrics, EmptyWindowGivesZeroSamples) {
  const std::vector<double> t{0.0, 1.0}, v{1.0, 2.0};
  const Metrics m = compute_metrics(t, v, v, v, 5.0, 6.0);
  EXPECT_EQ(m.samples, 0u);
  EXPECT_EQ(m.e_rms, 0.0);
}

TEST(Metrics, SineErrorRmsIsAmplitudeOverRootTwo) {
  std::vector<double> t, xd, x, u;
  for (int k = 0; k < 10000; ++k) {
    const double tk = k * 1e-4;
    t.push_back(tk);
    xd.push_back(5.0 - 2.0 * std::cos(2 * M_PI * tk));
    x.push_back(xd.back() + 0.01 * std::sin(2 * M_PI * 3 * tk));
    u.push_back(0.0);
  }
  const Metrics m = compute_metrics(t, xd, x, u, 0.0, 1.0);
  EXPECT_NEAR(m.e_rms, 0.01 / std::sqrt(2.0), 1e-6);
  EXPECT_NEAR(m.e_max, 0.01, 1e-6);
  EXPECT_NEAR(m.e_rl, 0.5, 1e-3);
}

TEST(Metrics, TrueErrorOverTheSameWindow) {
  const std::vector<double> t{-0.1, 0.0, 0.1, 0.2, 0.3};
  const std::vector<double> xd{5.0, 3.0, 5.0, 7.0, 5.0};
  const std::vector<double> x{9.0, 3.1, 4.8, 7.0, 5.3};
  const std::vector<double> xt{9.0, 3.05, 4.9, 6.9, 5.0};  // e_true = 0.05, -0.1, -0.1, 0 (first excluded)
  const std::vector<double> u{0.0, 1.0, 2.0, 4.0, 3.0};
  const Metrics m = compute_metrics(t, xd, x, xt, u, 0.0, 1.0);
  EXPECT_NEAR(m.e_rms_true, std::sqrt((0.0025 + 0.01 + 0.01 + 0.0) / 4.0), 1e-12);
  EXPECT_NEAR(m.e_max_true, 0.1, 1e-12);
  EXPECT_NEAR(m.e_rl_true, 100.0 * 0.1 / 2.0, 1e-10);
  EXPECT_NEAR(m.e_rms, std::sqrt((0.01 + 0.04 + 0.0 + 0.09) / 4.0), 1e-12);  // the measured ones unchanged
  // No true position (hardware): no true figures, not zeros.
  const Metrics h = compute_metrics(t, xd, x, std::vector<double>(5, NAN), u, 0.0, 1.0);
  EXPECT_TRUE(std::isnan(h.e_rms_true) && std::isnan(h.e_max_true) && std::isnan(h.e_rl_true));
  EXPECT_TRUE(std::isnan(compute_metrics(t, xd, x, u, 0.0, 1.0).e_max_true));
}

// A decaying start-up: |e| = 0.5 exp(-t/0.05) + 0.01 sin: the steady e_max over [1, 2) s is
// ~0.01, so |e| stays within 2 x 0.01 once 0.5 exp(-t/0.05) < ~0.01: t ~ 0.05 ln(50) = 0.196 s.
TEST(Metrics, StartUpFiguresAndSettlingTime) {
  std::vector<double> t, xd, x, u;
  const double dt = 1e-4;
  for (int k = -1000; k < 20000; ++k) {
    const double tk = k * dt;
    t.push_back(tk);
    xd.push_back(5.0);
    const double e = tk < 0 ? 0.0 : 0.5 * std::exp(-tk / 0.05) + 0.01 * std::sin(2 * M_PI * 50 * tk);
    x.push_back(5.0 + e);
    u.push_back(0.0);
  }
  const Metrics m = compute_metrics(t, xd, x, u, 1.0, 2.0);
  EXPECT_NEAR(m.e_max, 0.01, 1e-6);
  EXPECT_NEAR(m.e_max_run, 0.5, 1e-3);
  // e_rms over [0, 0.2): mostly the exponential, rms of 0.5 e^{-t/tau} over T is
  // 0.5 sqrt(tau (1 - e^{-2T/tau}) / (2T)).
  EXPECT_NEAR(m.e_rms_transient, 0.5 * std::sqrt(0.05 * (1 - std::exp(-8.0)) / 0.4), 0.005);
  // The last sample above 0.02: 0.5 e^{-t/0.05} + 0.01 sin(...) > 0.02.
  double last = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (t[i] >= 0.0 && std::abs(x[i] - xd[i]) > 2.0 * m.e_max) last = t[i];
  EXPECT_EQ(m.settling_time, last);
  EXPECT_GT(m.settling_time, 0.14);
  EXPECT_LT(m.settling_time, 0.2);
  // The same from an accumulator fed one sample at a time with its capacity (the step loop's).
  MetricsAccumulator acc(1.0, 2.0, 20000);
  for (std::size_t i = 0; i < t.size(); ++i) acc.add(t[i], xd[i], x[i], u[i]);
  EXPECT_EQ(acc.result().settling_time, m.settling_time);
  // A run that is within the band from the start settles at 0.
  const Metrics flat = compute_metrics(t, xd, xd, u, 1.0, 2.0);
  EXPECT_EQ(flat.settling_time, 0.0);
}

}  // namespace
}  // namespace pealab

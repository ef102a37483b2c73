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

}  // namespace
}  // namespace pealab

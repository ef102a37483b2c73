// OLNN-SMC (eqs. (28), (43), (44)): dead-zone of the adaptive gain, signs, divergence report.
#include <gtest/gtest.h>

#include <cmath>

#include "control/olnn_smc.hpp"

namespace pealab {
namespace {

std::vector<double> table1() {
  std::vector<double> v;
  for (const auto& p : OlnnSmc::param_schema()) v.push_back(p.default_value);
  return v;
}

constexpr double kH = 2e-4;

TEST(OlnnSmc, KsHatStopsAdaptingInsideTheDeadZone) {
  auto p = table1();
  p[OlnnSmc::kAlpha] = 10.0;
  p[OlnnSmc::kDelta] = 0.05;
  OlnnSmc c(p);
  c.reset(kH, 4.76);
  const double x0 = 5.0;
  c.step({0.0, x0}, {x0, 0, 0});
  // |e| = 0.04 um <= delta: sigma != 0 (lambda e), yet k_s_hat must not move.
  for (int k = 1; k <= 100; ++k) c.step({k * kH, x0 + 0.04}, {x0, 0, 0});
  EXPECT_NE(c.internals()[OlnnSmc::kSigma], 0.0);
  EXPECT_DOUBLE_EQ(c.internals()[OlnnSmc::kKsHat], p[OlnnSmc::kKs0]);
  // |e| = 0.06 um > delta: adaptation, k_s_hat' = alpha (|sigma| + k_alpha sigma) > 0.
  for (int k = 101; k <= 200; ++k) c.step({k * kH, x0 + 0.06}, {x0, 0, 0});
  const double ks = c.internals()[OlnnSmc::kKsHat];
  EXPECT_GT(ks, p[OlnnSmc::kKs0]);
  // Back inside: frozen at the value reached.
  for (int k = 201; k <= 300; ++k) c.step({k * kH, x0 - 0.03}, {x0, 0, 0});
  EXPECT_DOUBLE_EQ(c.internals()[OlnnSmc::kKsHat], ks);
}

TEST(OlnnSmc, StartsBumplessAndPushesBackAgainstTheError) {
  OlnnSmc c(table1());
  c.reset(kH, 4.76);
  const double x0 = 4.76 * 32064.0 / 30515.0;
  EXPECT_NEAR(c.step({0.0, x0}, {x0, 0, 0}), 4.76, 1e-9);  // -W_hat(0) Phi(x0) = u_hold
  // Stage above the reference: sigma > 0 and u_smc < 0 (e = x - xd, eq. (27)).
  OlnnSmc d(table1());
  d.reset(kH, 4.76);
  d.step({0.0, x0}, {x0, 0, 0});
  const double u = d.step({kH, x0 + 0.01}, {x0, 0, 0});
  EXPECT_GT(d.internals()[OlnnSmc::kSigma], 0.0);
  EXPECT_LT(d.internals()[OlnnSmc::kUSmc], 0.0);
  EXPECT_DOUBLE_EQ(u, d.internals()[OlnnSmc::kUNn] + d.internals()[OlnnSmc::kUSmc]);  // eq. (44)
}

TEST(OlnnSmc, UnstableLearningRateReportsDivergence) {
  auto p = table1();
  p[OlnnSmc::kRho] = 1e6;  // rho dt = 200 > 2: the Euler step of eq. (17) is unstable
  OlnnSmc c(p);
  c.reset(kH, 4.76);
  double u = 0.0;
  for (int k = 0; k < 5000 && std::isfinite(u); ++k) {
    const double t = k * kH, xd = 5.0 - 2.0 * std::cos(2 * M_PI * t);
    u = c.step({t, xd + 0.01 * std::sin(50 * t)}, {xd, 0, 0});
  }
  EXPECT_FALSE(std::isfinite(u));
}

}  // namespace
}  // namespace pealab

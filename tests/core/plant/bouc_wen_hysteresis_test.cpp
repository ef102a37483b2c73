#include "plant/bouc_wen_hysteresis.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace pealab {
namespace {

constexpr double kA = 0.2113, kB = 2.873, kG = 1.1585, kDp = 32064.0 / 30515.0;

// Reference: many tiny Euler steps of dw/du along the path (the continuous Bouc-Wen law).
double euler(double w, double du, int n) {
  const double h = du / n;
  for (int i = 0; i < n; ++i) w += kA * kDp * h - kB * std::abs(h) * w - kG * h * std::abs(w);
  return w;
}

TEST(BoucWenHysteresis, ExactUpdateMatchesFineEulerIntegration) {
  for (double w0 : {-0.04, -0.01, 0.0, 0.02, 0.05}) {
    for (double du : {-3.0, -0.5, -1e-4, 1e-4, 0.5, 3.0}) {
      BoucWenHysteresis bw(kA, kB, kG, kDp);
      bw.reset(w0);
      EXPECT_NEAR(bw.apply(du), euler(w0, du, 200000), 2e-6) << "w0=" << w0 << " du=" << du;
    }
  }
}

TEST(BoucWenHysteresis, SaturatesAtAdOverBPlusG) {
  BoucWenHysteresis bw(kA, kB, kG, kDp);
  bw.apply(20.0);
  EXPECT_NEAR(bw.w(), kA * kDp / (kB + kG), 1e-9);
  EXPECT_NEAR(bw.saturation(), 0.05507, 1e-5);
}

TEST(BoucWenHysteresis, ZeroIncrementLeavesStateUnchanged) {
  BoucWenHysteresis bw(kA, kB, kG, kDp);
  bw.apply(0.3);
  const double w = bw.w();
  EXPECT_EQ(bw.apply(0.0), w);
}

// Rate independence: the state depends only on the path, not on how finely it is sampled.
TEST(BoucWenHysteresis, PathSplitIntoManyStepsEqualsOneStep) {
  BoucWenHysteresis a(kA, kB, kG, kDp), b(kA, kB, kG, kDp);
  a.reset(-0.03);
  b.reset(-0.03);
  a.apply(1.7);
  for (int i = 0; i < 1700; ++i) b.apply(0.001);
  EXPECT_NEAR(a.w(), b.w(), 1e-12);
}

}  // namespace
}  // namespace pealab

namespace pealab {
namespace {

// Loop width of w at mid-input for a sampled sine input u = u0 - U cos(2 pi f t) at Ts = 0.2 ms:
// the gap between the falling and rising branches where u crosses u0.
double loop_width(double f) {
  BoucWenHysteresis bw(kA, kB, kG, kDp);
  const double u0 = 5.0 * 30515.0 / 32064.0, U = 2.0 * 30515.0 / 32064.0, Ts = 2e-4;
  const long n = static_cast<long>(std::llround(3.0 / f / Ts));  // three periods; use the last
  double u_prev = u0 - U, w_up = 0.0, w_down = 0.0;
  for (long k = 1; k <= n; ++k) {
    const double t = static_cast<double>(k) * Ts;
    const double u = u0 - U * std::cos(2.0 * 3.14159265358979323846 * f * t);
    bw.apply(u - u_prev);
    if (t > 2.0 / f) {
      if (u_prev < u0 && u >= u0) w_up = bw.w();
      if (u_prev > u0 && u <= u0) w_down = bw.w();
    }
    u_prev = u;
  }
  return w_up - w_down;  // w lags: lower on the way up (x = dp u - w is higher)
}

TEST(BoucWenHysteresis, LoopWidthIsRateIndependent) {
  const double w01 = loop_width(0.1), w1 = loop_width(1.0);
  // plant-and-paper.md §1: about 2.75 % of the 4 um peak-to-peak, i.e. about 0.11 um.
  EXPECT_NEAR(std::abs(w1), 0.11, 0.01);
  EXPECT_NEAR(w01, w1, 1e-4 * std::abs(w1));  // same path, different rate
}

}  // namespace
}  // namespace pealab

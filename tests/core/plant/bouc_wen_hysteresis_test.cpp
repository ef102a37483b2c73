#include "plant/bouc_wen_hysteresis.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <random>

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

namespace pealab {
namespace {

// The update as it was before the log1p-free test of the against-the-sign branch, verbatim: the
// class must give the same w, bit for bit, for every state and increment.
struct PreviousBoucWen {
  double Ad, B, G, k_o, k_s, winf_o, winf_s, w = 0.0;
  PreviousBoucWen(double A, double b, double g, double dp)
      : Ad(A * dp), B(b), G(g), k_o(b - g), k_s(b + g), winf_o(Ad / k_o), winf_s(Ad / k_s) {}
  static double relax(double w0, double s_Ad, double k, double w_inf, double L) {
    if (k == 0.0) return w0 + s_Ad * L;
    if (w_inf == w0) return w0;
    return w0 - (w_inf - w0) * std::expm1(-k * L);
  }
  double apply(double du) {
    if (du == 0.0) return w;
    const bool up = du > 0.0;
    const double s = up ? 1.0 : -1.0;
    double L = std::abs(du);
    if (s * w < 0.0) {
      double L_star;
      if (Ad == 0.0) L_star = INFINITY;
      else if (k_o == 0.0) L_star = std::abs(w) / Ad;
      else {
        const double arg = std::abs(w) * k_o / Ad;
        L_star = arg > -1.0 ? std::log1p(arg) / k_o : INFINITY;
      }
      if (L_star >= L) return w = relax(w, s * Ad, k_o, up ? winf_o : -winf_o, L);
      w = 0.0;
      L -= L_star;
    }
    return w = relax(w, s * Ad, k_s, up ? winf_s : -winf_s, L);
  }
};

TEST(BoucWenHysteresis, SameBitsAsThePreviousUpdate) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  // The paper's stage, one with B = G (k_o = 0), one with G > B (k_o < 0) and one without drive.
  const double params[][3] = {{kA, kB, kG}, {kA, 1.5, 1.5}, {kA, 1.0, 2.0}, {0.0, kB, kG}};
  for (const auto& p : params) {
    BoucWenHysteresis bw(p[0], p[1], p[2], kDp);
    PreviousBoucWen ref(p[0], p[1], p[2], kDp);
    std::int64_t mismatches = 0;
    for (int i = 0; i < 2000000; ++i) {
      // Increments from one DAC code (1.5e-4 V) to whole volts, log-uniform, either sign; now and
      // then a jump back to a state near w = 0, where the exact branch decides.
      const double du = (unit(rng) < 0.5 ? -1.0 : 1.0) * 1e-5 * std::pow(1e6, unit(rng));
      if (i % 1000 == 0) {
        const double w0 = (unit(rng) - 0.5) * 1e-6 * std::pow(1e4, unit(rng));
        bw.reset(w0);
        ref.w = w0;
      }
      const double a = bw.apply(du), b = ref.apply(du);
      if (std::memcmp(&a, &b, sizeof a) != 0) ++mismatches;
    }
    EXPECT_EQ(mismatches, 0) << "A " << p[0] << " B " << p[1] << " G " << p[2];
  }
}

}  // namespace
}  // namespace pealab

// LowPass2 (exact FOH/ZOH discretisation of 1/(tau s + 1)^2) and expm2.
#include <gtest/gtest.h>

#include <cmath>

#include "control/filters.hpp"

namespace pealab {
namespace {

// Reference: the continuous filter integrated with fine RK4 for an input linear between samples.
struct Fine {
  double p = 0, q = 0, tau;
  void run(double in0, double in1, double h, int n = 2000) {
    const double dt = h / n;
    auto f = [&](double pp, double qq, double s) {
      const double in = in0 + (in1 - in0) * s / h;
      return std::pair{qq, (in - pp - 2 * tau * qq) / (tau * tau)};
    };
    double s = 0;
    for (int i = 0; i < n; ++i, s += dt) {
      auto [a1, b1] = f(p, q, s);
      auto [a2, b2] = f(p + 0.5 * dt * a1, q + 0.5 * dt * b1, s + 0.5 * dt);
      auto [a3, b3] = f(p + 0.5 * dt * a2, q + 0.5 * dt * b2, s + 0.5 * dt);
      auto [a4, b4] = f(p + dt * a3, q + dt * b3, s + dt);
      p += dt / 6 * (a1 + 2 * a2 + 2 * a3 + a4);
      q += dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4);
    }
  }
};

TEST(LowPass2, FohMatchesTheContinuousFilterForPiecewiseLinearInput) {
  const double tau = 1.0 / (2 * M_PI * 100), h = 2e-4;
  LowPass2<1> f;
  f.configure(tau, h);
  f.reset(Eigen::Matrix<double, 1, 1>(1.0));
  Fine ref{1.0, 0.0, tau};
  double in_prev = 1.0;
  for (int k = 1; k <= 200; ++k) {
    const double in = 1.0 + std::sin(0.05 * k) + 0.01 * k;
    f.step_foh(Eigen::Matrix<double, 1, 1>(in));
    ref.run(in_prev, in, h);
    in_prev = in;
    ASSERT_NEAR(f.value()[0], ref.p, 1e-10) << k;
    ASSERT_NEAR(f.derivative()[0], ref.q, 1e-7) << k;
  }
  // s^2 Q2 from the states and the current input equals the continuous p''.
  EXPECT_NEAR(f.second_derivative()[0], (in_prev - ref.p - 2 * tau * ref.q) / (tau * tau), 1e-3);
}

TEST(LowPass2, ZohMatchesTheContinuousFilterForHeldInput) {
  const double tau = 1e-3, h = 2e-4;
  LowPass2<2> f;
  f.configure(tau, h);
  f.reset(Eigen::Vector2d(0.0, 0.0));
  Fine ref{0.0, 0.0, tau};
  for (int k = 0; k < 100; ++k) {
    const double u = (k / 10) % 2 ? 1.0 : -0.5;  // held square wave
    f.step_zoh(Eigen::Vector2d(u, 2 * u));
    ref.run(u, u, h);
    ASSERT_NEAR(f.value()[0], ref.p, 1e-10);
    ASSERT_NEAR(f.value()[1], 2 * ref.p, 1e-10);
  }
}

TEST(LowPass2, UnitDcGainAndDerivativeOfARamp) {
  LowPass2<1> f;
  f.configure(1e-3, 2e-4);
  f.reset(Eigen::Matrix<double, 1, 1>(0.0));
  for (int k = 1; k <= 500; ++k) f.step_foh(Eigen::Matrix<double, 1, 1>(3.0 * k * 2e-4));  // ramp 3 /s
  EXPECT_NEAR(f.derivative()[0], 3.0, 1e-9);              // s Q2 of a ramp: its slope
  EXPECT_NEAR(f.value()[0], 3.0 * (500 * 2e-4 - 2e-3), 1e-9);  // lags by 2 tau
}

TEST(Expm2, MatchesTheSeriesForRealComplexAndDoubleEigenvalues) {
  for (auto [k, c] : {std::pair{101.0, 0.644}, std::pair{100.0, 20.0}, std::pair{100.0, 50.0}}) {
    Eigen::Matrix2d A;
    A << 0, 1, -k, -c;
    const double h = 2e-3;
    Eigen::Matrix2d S = Eigen::Matrix2d::Identity(), term = Eigen::Matrix2d::Identity();
    for (int n = 1; n < 30; ++n) {
      term = term * A * h / n;
      S += term;
    }
    EXPECT_LT((expm2(A, h) - S).cwiseAbs().maxCoeff(), 1e-12) << k << " " << c;
  }
}

}  // namespace
}  // namespace pealab

#include "plant/pea_stage.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>

namespace pealab {
namespace {

PeaStage::Params params_without_hysteresis() {
  auto p = PeaStage::default_params();
  p[PeaStage::kBwA] = 0.0;
  return p;
}

// Holds u and integrates for `seconds` at Ts.
void hold(PeaStage& s, double u, double seconds, double Ts = 2e-4) {
  s.apply_input(u);
  const long n = std::lround(seconds / Ts);
  for (long i = 0; i < n; ++i) s.integrate(Ts, 0.0);
}

TEST(PeaStage, DefaultsAreThePlantMdValues) {
  const auto p = PeaStage::default_params();
  EXPECT_EQ(p[PeaStage::kB], 195.2);
  EXPECT_EQ(p[PeaStage::kK], 30515.0);
  EXPECT_EQ(p[PeaStage::kA], 32064.0);
  PeaStage s(p);
  EXPECT_NEAR(s.static_gain(), 1.0507619203670326, 1e-15);
  for (const auto& spec : PeaStage::schema()) EXPECT_TRUE(param_in_range(spec, spec.default_value)) << spec.name;
}

TEST(PeaStage, EquilibriumIsDpTimesU) {
  PeaStage s(PeaStage::default_params());
  s.reset_equilibrium(4.0);
  EXPECT_DOUBLE_EQ(s.x(), 4.0 * 32064.0 / 30515.0);
  hold(s, 4.0, 0.5);
  EXPECT_NEAR(s.x(), 4.0 * 32064.0 / 30515.0, 1e-12);  // nothing moves at rest
}

TEST(PeaStage, DcGainIsAOverK) {
  // Without hysteresis, after all creep has settled x = (a/k) u for any u.
  for (double k : {30515.0, 20000.0}) {
    auto p = params_without_hysteresis();
    p[PeaStage::kK] = k;
    PeaStage s(p);
    s.reset_equilibrium(2.0);
    hold(s, 6.0, 200.0, 1e-3);  // ten slow-creep time constants
    EXPECT_NEAR(s.x() / 6.0, 32064.0 / k, 1e-4 * 32064.0 / k);
  }
}

TEST(PeaStage, CreepDriftFollowsBothTimeConstants) {
  const auto p = params_without_hysteresis();
  PeaStage s(p);
  const double dp = s.static_gain(), du = 4.0, u0 = 3.0;
  s.reset_equilibrium(u0);
  s.apply_input(u0 + du);
  // Quasi-static after the fast linear transient: x = dp (u - sum g_i du e^{-t/tau_i}), seen
  // through the linear dynamics' lag of b/k (6.4 ms) for a slowly varying input.
  const double Ts = 2e-4;
  double t = 0.0;
  for (double t_check : {0.1, 0.3, 1.0, 5.0, 20.0, 60.0}) {
    while (t < t_check - 1e-12) {
      s.integrate(Ts, 0.0);
      t += Ts;
    }
    const double tl = t - p[PeaStage::kB] / p[PeaStage::kK];
    const double expected = dp * (u0 + du - du * (p[PeaStage::kG1] * std::exp(-tl / p[PeaStage::kTau1]) +
                                                  p[PeaStage::kG2] * std::exp(-tl / p[PeaStage::kTau2])));
    EXPECT_NEAR(s.x(), expected, 1e-4) << "t=" << t;  // the drift itself is 2e-2 .. 1.2e-1 um
  }
  // The total drift after the jump is dp (g1 + g2) du, 2.79 % of the step (plant-and-paper.md §1).
  EXPECT_NEAR((p[PeaStage::kG1] + p[PeaStage::kG2]) * 100.0, 2.786, 0.001);
}

TEST(PeaStage, InitialJumpIsReducedByCreepWeights) {
  PeaStage s(params_without_hysteresis());
  const double dp = s.static_gain();
  s.reset_equilibrium(0.0);
  hold(s, 5.0, 0.06);  // linear dynamics settle (poles at -97.6 rad/s), creep barely moves
  const auto& p = s.params();
  const double expected = dp * 5.0 * (1.0 - p[PeaStage::kG1] * std::exp(-0.06 / p[PeaStage::kTau1]) -
                                      p[PeaStage::kG2] * std::exp(-0.06 / p[PeaStage::kTau2]));
  EXPECT_NEAR(s.x(), expected, 5e-3);
}

TEST(PeaStage, SubstepsAreOneForThePaperStageAndGrowForLongSamples) {
  const auto p = PeaStage::default_params();
  EXPECT_EQ(PeaStage::substeps(p, 2e-4), 1);  // |lambda| Ts = 0.035 (plant-and-paper.md §2)
  EXPECT_NEAR(PeaStage::fastest_pole(p), std::sqrt(30515.0), 1e-9);
  EXPECT_EQ(PeaStage::substeps(p, 0.02), static_cast<int>(std::ceil(std::sqrt(30515.0) * 0.02 / 0.1)));
}

TEST(PeaStage, LongSampleStaysStableAndAccurate) {
  // dt = 20 ms is beyond one RK4 step's stability (|lambda| h = 3.5); substeps keep it exact.
  auto p = params_without_hysteresis();
  PeaStage coarse(p), fine(p);
  coarse.reset_equilibrium(2.0);
  fine.reset_equilibrium(2.0);
  coarse.apply_input(6.0);
  fine.apply_input(6.0);
  for (int i = 0; i < 50; ++i) {
    coarse.integrate(0.02, 0.0);
    for (int j = 0; j < 100; ++j) fine.integrate(2e-4, 0.0);
    ASSERT_NEAR(coarse.x(), fine.x(), 1e-5) << "sample " << i;
  }
}

// integrate() applies a precomputed map: it must be the RK4 of plant-and-paper.md §2 step 5, not
// another integrator. Reference: classical RK4 of the right-hand side, stepped directly, with
// hysteresis, creep, a disturbance, a varying input and n = 1 and n = 7 substeps (the map composes
// substeps by squaring); agreement to rounding, far below any integrator difference.
TEST(PeaStage, PrecomputedMapIsTheRk4StepToRounding) {
  const auto p = PeaStage::default_params();
  const double dp = p[PeaStage::kA] / p[PeaStage::kK];
  using S = std::array<double, 4>;
  const auto rhs = [&](const S& s, double u, double w, double d) {
    const double c = dp * (p[PeaStage::kG1] * (s[2] - u) + p[PeaStage::kG2] * (s[3] - u));
    return S{s[1],
             (-p[PeaStage::kB] * s[1] - p[PeaStage::kK] * s[0] + p[PeaStage::kK] * (dp * u - w + c) + d) / p[PeaStage::kM],
             (u - s[2]) / p[PeaStage::kTau1], (u - s[3]) / p[PeaStage::kTau2]};
  };
  const auto axpy = [](const S& a, double h, const S& b) {
    return S{a[0] + h * b[0], a[1] + h * b[1], a[2] + h * b[2], a[3] + h * b[3]};
  };
  for (double Ts : {2e-4, 4e-3}) {  // 4 ms: 7 substeps (|lambda| h / n <= 0.1)
    const int n = PeaStage::substeps(p, Ts);
    PeaStage stage(p);
    stage.reset_equilibrium(3.0);
    S s{stage.x(), 0.0, 3.0, 3.0};
    double max_diff = 0.0;
    for (int k = 0; k < 2000; ++k) {
      const double u = 5.0 + 4.0 * std::sin(0.01 * k), d = k > 1000 ? 3e4 : 0.0;
      stage.apply_input(u);
      const double w = stage.w(), h = Ts / n;
      for (int i = 0; i < n; ++i) {
        const S k1 = rhs(s, u, w, d), k2 = rhs(axpy(s, 0.5 * h, k1), u, w, d);
        const S k3 = rhs(axpy(s, 0.5 * h, k2), u, w, d), k4 = rhs(axpy(s, h, k3), u, w, d);
        for (int j = 0; j < 4; ++j) s[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j]);
      }
      stage.integrate(Ts, d);
      max_diff = std::max({max_diff, std::abs(stage.x() - s[0]), std::abs(stage.z1() - s[2]),
                           std::abs(stage.z2() - s[3]), 1e-3 * std::abs(stage.v() - s[1])});
    }
    EXPECT_GT(n, Ts > 1e-3 ? 1 : 0);
    EXPECT_EQ(n == 1, Ts < 1e-3);
    EXPECT_LT(max_diff, 1e-11) << "Ts " << Ts << ", " << n << " substeps";
  }
}

TEST(PeaStage, DisturbanceShiftsEquilibriumByDOverK) {
  PeaStage s(params_without_hysteresis());
  s.reset_equilibrium(5.0);
  const double x0 = s.x();
  for (int i = 0; i < 5000; ++i) s.integrate(2e-4, 30515.0 * 1.0);  // d = k * 1 um
  EXPECT_NEAR(s.x() - x0, 1.0, 1e-3);
}

}  // namespace
}  // namespace pealab

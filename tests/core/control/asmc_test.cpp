// ASMC (eq. (47)): the nominal servo and the stage following the nominal model.
#include <gtest/gtest.h>

#include <cmath>

#include "control/asmc.hpp"
#include "experiment/experiment.hpp"

namespace pealab {
namespace {

std::vector<double> table1() {
  std::vector<double> v;
  for (const auto& p : Asmc::param_schema()) v.push_back(p.default_value);
  return v;
}

// Linear stage (no hysteresis, no creep): the identified model is then exact.
PeaStage::Params linear_plant() {
  auto p = PeaStage::default_params();
  p[PeaStage::kBwA] = 0.0;
  p[PeaStage::kG1] = p[PeaStage::kG2] = 0.0;
  return p;
}

TEST(Asmc, NominalModelFollowsItsServoDynamics) {
  // Reference step 4 -> 6 um at t = 0: x_n obeys e_r'' + k_v e_r' + k_p e_r = 0 from e_r(0) = 2.
  ExperimentConfig c;
  c.duration = 1.0;
  c.settle = 0.2;
  c.backend.plant = linear_plant();
  c.reference.type = ReferenceConfig::Type::kStep;
  c.reference.initial = 4.0;
  c.reference.final_value = 6.0;
  c.reference.time = 0.1;
  c.controller.type = "asmc";
  c.controller.params = table1();
  Experiment e(c);
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  const auto t = e.trace().channel("t"), xn = e.trace().channel("x_n");
  const double kp = 101.0, kv = 0.644, z = kv / 2, wd = std::sqrt(kp - z * z);
  // The step is seen at the first sample at or after 0.1 s; FOH spreads it over that sample.
  double t_step = 0.0;
  for (std::size_t i = 0; i < t.size(); ++i)
    if (e.trace().channel("xd")[i] > 5.0) { t_step = t[i] - 1e-4; break; }
  std::size_t checked = 0;
  for (std::size_t i = 0; i < t.size(); i += 37) {
    if (t[i] < 0.0) continue;
    const double s = t[i] - t_step;
    const double er = s < 0 ? 2.0 : 2.0 * std::exp(-z * s) * (std::cos(wd * s) + z / wd * std::sin(wd * s));
    ASSERT_NEAR(xn[i], 6.0 - er, 2e-5) << t[i];
    ++checked;
  }
  EXPECT_GT(checked, 100u);
}

TEST(Asmc, StageFollowsTheNominalModel) {
  // With Table 1's servo the nominal model swings slowly (1.6 Hz, lightly damped) after the
  // step; the stage must track x_n, not xd: |x - x_n| << |xd - x_n|.
  ExperimentConfig c;
  c.duration = 1.0;
  c.settle = 0.2;
  c.backend.plant = linear_plant();
  c.reference.type = ReferenceConfig::Type::kStep;
  c.reference.initial = 4.0;
  c.reference.final_value = 6.0;
  c.reference.time = 0.1;
  c.controller.type = "asmc";
  c.controller.params = table1();
  Experiment e(c);
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  const auto t = e.trace().channel("t"), xd = e.trace().channel("xd"), xn = e.trace().channel("x_n"),
             x = e.trace().channel("x_true");
  double max_ep = 0, max_er = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < 0.05) continue;
    max_ep = std::max(max_ep, std::abs(x[i] - xn[i]));
    max_er = std::max(max_er, std::abs(xd[i] - xn[i]));
  }
  EXPECT_GT(max_er, 1.0);
  EXPECT_LT(max_ep, 0.03 * max_er);
}

TEST(Asmc, KsAdaptsOnlyOutsideTheBoundaryLayer) {
  auto p = table1();
  p[Asmc::kKsRate] = 10.0;
  p[Asmc::kEpsilon] = 1.0;
  Asmc c(p);
  c.reset(2e-4, 4.76);
  c.step({0.0, 5.0}, {5.0, 0, 0});
  for (int k = 1; k < 10; ++k) c.step({k * 2e-4, 5.0}, {5.0, 0, 0});  // sigma2 = 0: inside
  EXPECT_DOUBLE_EQ(c.internals()[Asmc::kKsHat], p[Asmc::kKs]);
  Asmc d(p);
  d.reset(2e-4, 4.76);
  d.step({0.0, 5.0}, {5.0, 0, 0});
  d.step({2e-4, 5.5}, {5.0, 0, 0});  // e_p jumps: sigma2 ~ lambda2 * 0.5 >> epsilon
  EXPECT_GT(d.internals()[Asmc::kKsHat], p[Asmc::kKs]);
}

}  // namespace
}  // namespace pealab

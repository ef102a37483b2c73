// PID+DOB (eqs. (45)-(46)): error sign, rejection of the input step, DOB versus PID alone.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "control/pid_dob.hpp"
#include "experiment/experiment.hpp"

namespace pealab {
namespace {

// Constant reference at 5 um; the paper's input step of "1 um" (plant-and-paper.md §7) at t = 0.5 s.
ExperimentConfig step_disturbance(std::vector<double> params) {
  ExperimentConfig c;
  c.duration = 1.5;
  c.settle = 0.5;
  c.reference.type = ReferenceConfig::Type::kStep;
  c.reference.initial = c.reference.final_value = 5.0;
  c.disturbances = {{DisturbanceConfig::Type::kStep, 0.5, 1.0}};
  c.controller.type = "pid_dob";
  c.controller.params = std::move(params);
  return c;
}

std::vector<double> table1() {
  const auto s = PidDob::param_schema();
  std::vector<double> v;
  for (const auto& p : s) v.push_back(p.default_value);
  return v;
}

double max_abs_e(const Experiment& e, double from, double to) { return e.metrics(from, to).e_max; }

TEST(PidDob, RejectsTheInputStep) {
  Experiment e(step_disturbance(table1()));
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  // Open loop the step moves the stage by 1 um (and the resonance overshoots); PID+DOB holds
  // the transient to about a quarter of that and brings it back to the ADC resolution.
  EXPECT_LT(max_abs_e(e, 0.5, 1.5), 0.3);
  EXPECT_LT(max_abs_e(e, 1.0, 1.5), 0.002);
  EXPECT_LT(max_abs_e(e, 0.0, 0.5), 0.001);  // before the step: on the reference
}

TEST(PidDob, TheObserverDoesTheRejection) {
  auto slow = table1();
  slow[PidDob::kQBandwidth] = 0.1;  // observer far slower than the loop: PID alone
  Experiment with(step_disturbance(table1())), without(step_disturbance(slow));
  with.run();
  without.run();
  EXPECT_LT(max_abs_e(with, 0.5, 1.5), 0.5 * max_abs_e(without, 0.5, 1.5));
}

TEST(PidDob, ErrorSignIsNegativeFeedback) {
  PidDob c(table1());
  c.reset(2e-4, 4.76);
  // Stage above the reference: the command must go down (e = xd - x in eq. (46)).
  const double u_lo = c.step({0.0, 5.0}, {5.0, 0, 0});
  PidDob d(table1());
  d.reset(2e-4, 4.76);
  d.step({0.0, 5.0}, {5.0, 0, 0});
  const double u_hi = d.step({2e-4, 5.0}, {4.9, 0, 0});
  EXPECT_LT(u_hi, u_lo);
}

TEST(PidDob, BumplessStartAndNoWindupAtTheRail) {
  PidDob c(table1());
  c.reset(2e-4, 4.76);
  EXPECT_NEAR(c.step({0.0, 4.76 * 32064.0 / 30515.0}, {4.76 * 32064.0 / 30515.0, 0, 0}), 4.76, 1e-9);
  // A reference far above the stroke saturates the command; the integrator must not run away.
  for (int k = 1; k < 20000; ++k) c.step({k * 2e-4, 5.0}, {50.0, 0, 0});
  EXPECT_LT(std::abs(c.internals()[PidDob::kEInt]), 100.0);
}

}  // namespace
}  // namespace pealab

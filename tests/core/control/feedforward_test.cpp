// The baselines' feedforward (two degrees of freedom): 1 = the nominal model's inverse on the
// reference's exact derivatives, 2 = also the inverse of the nominal Bouc-Wen hysteresis. With
// Table 1's feedback gains unchanged: on the linear stage the model inverse alone removes the
// tracking error the feedback leaves; on the hysteretic stage the inverse hysteresis takes what
// remains; the feedback part (loop) is unchanged, and feedforward 0 is the paper's law.
#include <gtest/gtest.h>

#include <cmath>

#include "control/asmc.hpp"
#include "control/pid_dob.hpp"
#include "experiment/experiment.hpp"
#include "experiment/loop_probe.hpp"
#include "experiment/paper_scenarios.hpp"

namespace pealab {
namespace {

// ASMC's feedback gains of the order of the tuned ones (Table 1's ASMC drifts by microns: it
// cancels the stiffness and puts back almost none, so no feedforward can show there).
std::vector<double> gains(const char* type) {
  const auto* info = find_controller(type);
  auto p = default_params(*info);
  auto set = [&](const char* n, double v) { p[*find_param(info->schema, n)] = v; };
  set("k_p", 2.7e6), set("k_v", 6.5e3), set("lambda2", 1.4e3), set("k_c", 1.8e3), set("k_s", 1.6), set("epsilon", 1.9);
  set("k_s_rate", 7.7), set("v_bandwidth_hz", 800.0);
  return p;
}

ExperimentConfig sine(const char* type, double ff, double hz, bool linear, bool table1 = false) {
  auto c = find_paper_scenario(hz == 10.0 ? "sine_10hz" : "sine_1hz")->config;
  c.controller.type = type;
  const auto* info = find_controller(type);
  c.controller.params = table1 || std::string(type) != "asmc" ? default_params(*info) : gains(type);
  c.controller.params[*find_param(info->schema, "feedforward")] = ff;
  if (linear) {
    c.backend.plant[PeaStage::kBwA] = 0.0;
    c.backend.plant[PeaStage::kG1] = c.backend.plant[PeaStage::kG2] = 0.0;
    c.backend.quantize = false;
  }
  return c;
}

double e_rms(const ExperimentConfig& c) {
  Experiment e(c);
  EXPECT_EQ(e.run(), RunStatus::kCompleted) << c.controller.type;
  return e.metrics().e_rms;
}

TEST(Feedforward, PidDobModelInverseTracksTheLinearStage) {
  const double fb = e_rms(sine("pid_dob", 0, 10.0, true, true)), ff = e_rms(sine("pid_dob", 1, 10.0, true, true));
  std::printf("PID+DOB Table 1, linear stage, 10 Hz: e_rms %.4g um without, %.4g um with feedforward\n", fb, ff);
  EXPECT_GT(fb, 0.1);  // Table 1's crossover near 23 Hz: 10 Hz is not tracked by feedback
  // The exact inverse of the exact model, but of a continuous input: the DAC holds each sample,
  // half a sample of delay (6 mrad at 10 Hz) that the feedback corrects only in part.
  EXPECT_LT(ff, 1e-2 * fb);
}

// With Table 1's slow PID+DOB the hysteresis is what the model inverse leaves, and its inverse
// takes most of it; ASMC's high-gain sliding mode leaves little to take, and it is not worse.
TEST(Feedforward, InverseHysteresisTakesWhatTheModelInverseLeaves) {
  const double p1 = e_rms(sine("pid_dob", 1, 1.0, false, true)), p2 = e_rms(sine("pid_dob", 2, 1.0, false, true));
  const double a1 = e_rms(sine("asmc", 1, 1.0, false)), a2 = e_rms(sine("asmc", 2, 1.0, false));
  std::printf("nominal stage, 1 Hz, e_rms model inverse / + inverse hysteresis: PID+DOB (Table 1) %.4g / %.4g um, "
              "ASMC %.4g / %.4g um\n", p1, p2, a1, a2);
  EXPECT_LT(p2, 0.7 * p1);
  EXPECT_LT(a2, 1.05 * a1);
}

TEST(Feedforward, AsmcOneTakesTheReferenceAsItsNominalTrajectory) {
  auto c = sine("asmc", 1, 10.0, false);
  Experiment e(c);
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  const auto xn = e.trace().channel("x_n"), xd = e.trace().channel("xd");
  for (std::size_t i = 0; i < xn.size(); ++i) ASSERT_EQ(xn[i], xd[i]);
  // ASMC's x_n converges to xd anyway (its servo is driven by xd''), so the steady error is
  // nearly the same: ASMC already carries the nominal model's inverse.
  const double ff0 = e_rms(sine("asmc", 0, 10.0, false));
  std::printf("ASMC, nominal stage, 10 Hz: e_rms %.4g um (x_n from the servo), %.4g um (x_n = xd)\n", ff0, e.metrics().e_rms);
  EXPECT_NEAR(e.metrics().e_rms, ff0, 0.2 * ff0);
}

// The feedforward does not touch the loop: the probe measures the same S with and without it.
TEST(Feedforward, TheLoopIsTheSame) {
  for (const char* type : {"pid_dob", "asmc"}) {
    auto c = loop_probe_config();
    c.backend.quantize = false;
    c.backend.plant[PeaStage::kBwA] = 0.0;
    c.backend.plant[PeaStage::kG1] = c.backend.plant[PeaStage::kG2] = 0.0;
    c.controller.type = type;
    const auto* info = find_controller(type);
    auto p = default_params(*info);
    Experiment a(c);
    a.run();
    p[*find_param(info->schema, "feedforward")] = 1.0;
    c.controller.params = p;
    Experiment b(c);
    b.run();
    const auto la = a.loop_response(), lb = b.loop_response();
    ASSERT_TRUE(la && lb);
    EXPECT_NEAR(la->loop.margins.ms_db, lb->loop.margins.ms_db, 1e-3) << type;
  }
}

TEST(Feedforward, ParameterIsChecked) {
  const auto* info = find_controller("pid_dob");
  auto p = default_params(*info);
  p[*find_param(info->schema, "feedforward")] = 1.5;  // an integer parameter
  EXPECT_TRUE(check_controller_params(*info, p));
  p[*find_param(info->schema, "feedforward")] = 2.0;
  p[*find_param(info->schema, "bw_g_hat")] = 5.0;  // |G| > B: an unbounded loop
  EXPECT_TRUE(check_controller_params(*info, p));
}

}  // namespace
}  // namespace pealab

// HardwareStage enforces a stage's safety limits below the controller: clamp, slew limit, the
// measurement window, non-finite measurements, link loss, an external fault request, and the
// ramp to safe_u within ramp_time. Driven with a FakeStageIo, sample by sample.
#include "stages/hardware_stage.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "experiment/experiment.hpp"
#include "support/fake_stage_io.hpp"

namespace pealab::stages {
namespace {

using testing::FakeStageIo;

SafetyLimits limits() {
  SafetyLimits L;
  L.u_min = 1.0;
  L.u_max = 9.0;
  L.max_slew = 1000.0;  // V/s: 1 V per sample at dt = 1 ms
  L.x_min = -1.0;
  L.x_max = 12.0;
  L.safe_u = 2.0;
  L.ramp_time = 0.01;  // 10 samples at 1 ms
  L.max_lost = 3;
  return L;
}

struct Rig {
  FakeStageIo* io;
  HardwareStage stage;
  explicit Rig(SafetyLimits L = limits(), double dt = 1e-3)
      : io(new FakeStageIo), stage(std::unique_ptr<StageIo>(io), L, dt) {
    stage.reset(1, 5.0);
  }
  // One sample as the Experiment does it: read, write, advance.
  double sample(double u_cmd) {
    stage.read();
    const double u = stage.write(u_cmd);
    stage.advance(1e-3, 0.0);
    return u;
  }
};

TEST(HardwareStage, HoldIsClampedAndBegins) {
  FakeStageIo* io = new FakeStageIo;
  HardwareStage s(std::unique_ptr<StageIo>(io), limits(), 1e-3);
  s.reset(7, 20.0);
  EXPECT_TRUE(io->began);
  EXPECT_EQ(io->u_hold, 9.0);
  EXPECT_EQ(s.last_output(), 9.0);
  EXPECT_TRUE(std::isnan(s.true_position()));
  EXPECT_EQ(s.dac(-3.0), 1.0);
}

TEST(HardwareStage, ClampsEveryCommandToULimits) {
  Rig r;
  // From 5 V, the slew limit allows 1 V per sample: walk up to the clamp at 9 V.
  for (int i = 0; i < 10; ++i) r.sample(100.0);
  EXPECT_EQ(r.stage.last_output(), 9.0);
  for (double u : r.io->commands) EXPECT_LE(u, 9.0);
  for (int i = 0; i < 12; ++i) r.sample(-100.0);
  EXPECT_EQ(r.stage.last_output(), 1.0);
  for (double u : r.io->commands) EXPECT_GE(u, 1.0);
  EXPECT_GT(r.stage.clamped(), 0);
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
}

TEST(HardwareStage, SlewLimitsEachStepToMaxSlewDt) {
  Rig r;
  EXPECT_DOUBLE_EQ(r.sample(9.0), 6.0);  // 5 + 1000 V/s x 1 ms
  EXPECT_DOUBLE_EQ(r.sample(9.0), 7.0);
  EXPECT_DOUBLE_EQ(r.sample(7.5), 7.5);  // within the limit: as commanded
  EXPECT_DOUBLE_EQ(r.sample(1.0), 6.5);
  EXPECT_EQ(r.stage.slewed(), 3);
  // A non-finite command holds the output (the Experiment faults such a run before, anyway).
  EXPECT_DOUBLE_EQ(r.sample(NAN), 6.5);
}

TEST(HardwareStage, MeasurementOutsideTheWindowFaults) {
  Rig r;
  r.io->override_from = 3;
  r.io->x_override = 12.5;
  for (int i = 0; i < 3; ++i) r.sample(5.0);
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  EXPECT_DOUBLE_EQ(r.stage.read(), 12.5);  // the offending measurement is still reported (recorded)
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_STREQ(r.stage.fault_reason(), "measurement outside the safety window [x_min, x_max]");
  EXPECT_FALSE(r.stage.healthy());
  // Faulted: the controller's commands no longer reach the stage; the last output holds.
  EXPECT_DOUBLE_EQ(r.stage.write(9.0), 5.0);
}

TEST(HardwareStage, NonFiniteMeasurementFaults) {
  Rig r;
  r.io->nan_at = 2;
  r.sample(5.0);
  r.sample(5.0);
  const double x = r.stage.read();
  EXPECT_TRUE(std::isfinite(x));  // the controller never sees NaN
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_STREQ(r.stage.fault_reason(), "measurement is not finite");
}

TEST(HardwareStage, MaxLostConsecutiveSamplesAreALinkLoss) {
  Rig r;
  r.io->drop_from = 4;
  for (int i = 0; i < 4; ++i) r.sample(5.0);
  const double before = r.stage.read();  // k = 4: lost 1
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  EXPECT_DOUBLE_EQ(before, 5.0);        // held: the last measurement
  r.stage.write(5.0);
  r.stage.advance(1e-3, 0);
  r.sample(5.0);                        // lost 2
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  r.sample(5.0);                        // lost 3 = max_lost
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_EQ(std::string(r.stage.fault_reason()).rfind("link lost", 0), 0u);
  EXPECT_EQ(r.stage.lost(), 3);
}

TEST(HardwareStage, IsolatedLossesBelowMaxLostDoNotFault) {
  Rig r;
  for (int k = 0; k < 50; ++k) {
    r.io->drop_from = (k % 3 == 0) ? k : -1;  // every third sample lost, never 3 in a row
    r.sample(5.0);
  }
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  EXPECT_GT(r.stage.lost(), 10);
}

TEST(HardwareStage, RequestedFaultTakesEffectAtTheNextSample) {
  Rig r;
  r.sample(5.0);
  r.stage.request_fault("emergency stop");
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  r.sample(9.0);
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_STREQ(r.stage.fault_reason(), "emergency stop");
  EXPECT_DOUBLE_EQ(r.stage.last_output(), 5.0);  // the command of the faulting sample did not pass
}

TEST(HardwareStage, RampReachesSafeUWithinRampTime) {
  Rig r;
  for (int i = 0; i < 4; ++i) r.sample(9.0);
  ASSERT_DOUBLE_EQ(r.stage.last_output(), 9.0);
  r.stage.ramp_to_safe();
  const std::size_t first = r.io->commands.size();
  int n = 0;
  while (!r.stage.ramp_step()) ASSERT_LT(++n, 1000);
  ++n;
  EXPECT_EQ(n, 10);  // ceil(ramp_time / dt) samples
  ASSERT_EQ(r.io->commands.size(), first + 10);
  EXPECT_DOUBLE_EQ(r.io->commands.back(), 2.0);
  // Monotone, and each step within max_slew dt (7 V over 10 samples = 0.7 V < 1 V).
  double prev = 9.0;
  for (std::size_t i = first; i < r.io->commands.size(); ++i) {
    EXPECT_LE(r.io->commands[i], prev + 1e-12);
    EXPECT_LE(prev - r.io->commands[i], 1.0 + 1e-12);
    prev = r.io->commands[i];
  }
  EXPECT_TRUE(r.stage.ramp_step());  // done stays done, nothing more sent
  EXPECT_EQ(r.io->commands.size(), first + 10);
}

TEST(HardwareStage, RampRunsAfterAFaultEvenWithTheLinkLost) {
  Rig r;
  r.io->drop_from = 2;
  for (int i = 0; i < 6; ++i) r.sample(5.0);
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  r.stage.ramp_to_safe();
  while (!r.stage.ramp_step()) {
  }
  EXPECT_DOUBLE_EQ(r.io->commands.back(), 2.0);  // commanded anyway: the far side may still hear it
}

// The core extension: a backend fault ends the Experiment as `faulted` with the backend's reason,
// and the samples up to the fault are kept.
TEST(HardwareStage, ExperimentEndsFaultedWithTheReason) {
  ExperimentConfig cfg;
  cfg.duration = 0.05;
  cfg.settle = 0.0;
  cfg.dt = 1e-3;
  cfg.backend.type = "stage";
  cfg.reference.type = ReferenceConfig::Type::kSine;
  auto* io = new FakeStageIo;
  io->drop_from = 10;
  SafetyLimits L = limits();
  L.u_min = 0.0;
  L.u_max = 10.0;
  Experiment exp(cfg, std::make_unique<HardwareStage>(std::unique_ptr<StageIo>(io), L, cfg.dt));
  EXPECT_EQ(exp.run(), RunStatus::kFaulted);
  EXPECT_STREQ(to_string(exp.status()), "faulted");
  EXPECT_EQ(std::string(exp.divergence_reason()).rfind("link lost", 0), 0u);
  EXPECT_EQ(exp.steps_done(), 13);  // samples 0..12: the third lost one (k = 12) faults
  EXPECT_TRUE(std::isnan(exp.trace().channel(3)[0]));  // x_true: unknown on hardware
}

}  // namespace
}  // namespace pealab::stages

// HardwareStage enforces a stage's safety limits below the controller: clamp (after
// quantisation), slew limit from the first command to the last (pre- and post-roll), the
// measurement window, the ADC's rails, the far side's fault flags and applied code, non-finite
// measurements, link loss, an external fault request, a supervisor's take-over, and the ramp to
// safe_u within ramp_time. Driven with a FakeStageIo, sample by sample.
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
  FakeStageIo fake;
  FakeStageIo* io = &fake;
  HardwareStage stage;
  // Begins at 5 V: from safe_u (2 V) at 1 V per sample that is a pre-roll of 3 samples, run here.
  explicit Rig(SafetyLimits L = limits(), double dt = 1e-3, double hold = 5.0) : stage(fake, L, dt) {
    stage.reset(1, hold);
    while (!stage.pre_roll_step()) {
    }
    fake.commands.clear();
    fake.command_samples.clear();
  }
  // One sample as the Experiment does it: read, write, advance.
  double sample(double u_cmd) {
    stage.read();
    const double u = stage.write(u_cmd);
    stage.advance(1e-3, 0.0);
    return u;
  }
};

TEST(HardwareStage, HoldIsClampedAndBeginsAfterAPreRollFromSafeU) {
  FakeStageIo io;
  HardwareStage s(io, limits(), 1e-3);
  s.reset(7, 20.0);
  EXPECT_TRUE(io.began);
  EXPECT_EQ(io.u_hold, 2.0) << "the far side begins where the stage rests: safe_u";
  EXPECT_EQ(s.pre_roll_left(), 7);  // 2 V -> 9 V at max_slew dt = 1 V a sample
  int n = 0;
  while (!s.pre_roll_step()) ++n;
  EXPECT_EQ(n + 1, 7);
  ASSERT_EQ(io.begins.size(), 2u);
  EXPECT_EQ(io.begins[1], 9.0) << "then begins again at the clamped hold voltage, same code";
  EXPECT_EQ(io.commands.back(), 9.0);
  EXPECT_EQ(s.last_output(), 9.0);
  EXPECT_EQ(s.roll().pre_u.size(), 7u);
  EXPECT_TRUE(std::isnan(s.true_position()));
  EXPECT_EQ(s.dac(-3.0), 1.0);
}

TEST(HardwareStage, AHoldWithinOneSlewStepBeginsThereWithoutPreRoll) {
  FakeStageIo io;
  HardwareStage s(io, limits(), 1e-3);
  s.reset(7, 2.5);
  EXPECT_EQ(s.pre_roll_left(), 0);
  EXPECT_EQ(io.u_hold, 2.5);
  EXPECT_TRUE(s.pre_roll_step());
  EXPECT_TRUE(io.commands.empty());
}

// Nothing on the wire, begin to safe, ever moves by more than max_slew dt plus one DAC code:
// a whole run with a controller that asks for the extremes, then the post-roll and safe.
TEST(HardwareStage, NoTwoConsecutiveCodesOnTheWireDifferByMoreThanTheSlewStepPlusOneCode) {
  SafetyLimits L = limits();
  L.u_min = 0.0;
  L.u_max = 10.0;
  L.safe_u = 0.0;
  L.max_slew = 200.0;  // 0.2 V per sample at 1 ms
  L.ramp_time = 0.05;
  FakeStageIo io;
  io.quantum = 10.0 / 65535.0;
  HardwareStage s(io, L, 1e-3);
  s.reset(1, 8.09);  // the hold voltage of a client's reference: 8.09 V away from safe_u
  EXPECT_EQ(s.pre_roll_left(), 41);
  while (!s.pre_roll_step()) {
  }
  for (int k = 0; k < 200; ++k) {
    s.read();
    s.write(k % 40 < 20 ? 1e3 : -1e3);
    s.advance(1e-3, 0);
  }
  s.ramp_to_safe();
  while (!s.ramp_step()) {
  }
  io.hold_safe(L.safe_u, 0.1);
  ASSERT_GT(io.wire.size(), 250u);
  EXPECT_EQ(io.wire.front(), 0.0);
  EXPECT_EQ(io.wire.back(), 0.0);
  for (std::size_t i = 1; i < io.wire.size(); ++i)
    EXPECT_LE(std::abs(io.wire[i] - io.wire[i - 1]), 0.2 + io.quantum + 1e-12) << "wire message " << i;
}

// The clamp holds for the code actually sent: u_max between two codes rounds down, never up.
TEST(HardwareStage, TheClampAppliesToTheQuantisedCode) {
  SafetyLimits L = limits();
  L.u_max = 9.0;
  FakeStageIo fake;
  fake.quantum = 0.7;  // codes at ..., 8.4, 9.1, ...: 9.0 itself is not one
  HardwareStage s(fake, L, 1e-3);
  s.reset(1, 20.0);
  while (!s.pre_roll_step()) {
  }
  EXPECT_LE(s.last_output(), 9.0);
  for (int i = 0; i < 10; ++i) {
    s.read();
    EXPECT_LE(s.write(100.0), 9.0);
    s.advance(1e-3, 0);
  }
  for (double u : fake.wire) EXPECT_LE(u, 9.0);
  EXPECT_DOUBLE_EQ(s.last_output(), 8.4);
  EXPECT_GE(s.dac(1.0), 1.0);  // and the low end rounds up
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
  FakeStageIo io;
  io.drop_from = 10;
  SafetyLimits L = limits();
  L.u_min = 0.0;
  L.u_max = 10.0;
  Experiment exp(cfg, std::make_unique<HardwareStage>(io, L, cfg.dt));
  EXPECT_EQ(exp.run(), RunStatus::kFaulted);
  EXPECT_STREQ(to_string(exp.status()), "faulted");
  EXPECT_EQ(std::string(exp.divergence_reason()).rfind("link lost", 0), 0u);
  EXPECT_EQ(exp.steps_done(), 13);  // samples 0..12: the third lost one (k = 12) faults
  EXPECT_TRUE(std::isnan(exp.trace().channel(3)[0]));  // x_true: unknown on hardware
}

TEST(HardwareStage, AFarSideFaultFlagFaultsWithinOneSampleNamingIt) {
  Rig r;
  r.io->fault_from = 3;
  for (int i = 0; i < 3; ++i) r.sample(5.0);
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  r.sample(5.0);  // k = 3: its reply carries the flag
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_STREQ(r.stage.fault_reason(), "far side: watchdog tripped, output safe");
  EXPECT_DOUBLE_EQ(r.stage.write(9.0), 5.0) << "faulted: the command no longer passes";
}

TEST(HardwareStage, AReadingAtTheAdcRailFaultsEvenInsideTheWindow) {
  Rig r;
  r.io->rail_from = 2;
  r.sample(5.0);
  r.sample(5.0);
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  r.sample(5.0);
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_STREQ(r.stage.fault_reason(), "measurement at the ADC rail");
}

TEST(HardwareStage, AnAppliedCodeOffTheCommandForMaxLostSamplesFaults) {
  Rig r;  // max_lost 3
  r.io->mismatch_from = 2;
  r.sample(5.0);
  r.sample(5.0);
  r.sample(5.0);  // k = 2: 1
  r.sample(5.0);  // 2
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
  r.sample(5.0);  // 3 in a row
  ASSERT_NE(r.stage.fault_reason(), nullptr);
  EXPECT_EQ(std::string(r.stage.fault_reason()).rfind("far side: applied DAC code differs", 0), 0u);
}

TEST(HardwareStage, AnAppliedCodeOffOnlyNowAndThenDoesNotFault) {
  Rig r;
  for (int k = 0; k < 30; ++k) {
    r.io->mismatch_from = k % 3 == 0 ? 0 : -1;  // every third reply off: never max_lost in a row
    r.sample(5.0);
  }
  EXPECT_EQ(r.stage.fault_reason(), nullptr);
}

// A supervisor that takes over (the controller did not return) faults the stage and keeps the
// loop off the link: what the loop reads or writes afterwards never reaches the far side.
TEST(HardwareStage, ATakeOverKeepsTheLoopOffTheLink) {
  Rig r;
  r.sample(5.0);
  r.stage.read();
  EXPECT_GT(r.stage.controller_since_ns(), 0) << "read returned: the controller has the sample";
  EXPECT_TRUE(r.stage.take_over("controller did not return within 10 ms (10 periods)", 1'000'000));
  EXPECT_TRUE(r.stage.taken_over());
  EXPECT_STREQ(r.stage.fault_reason(), "controller did not return within 10 ms (10 periods)");
  const auto sent = r.io->commands.size();
  const auto reads = r.io->reads;
  r.stage.write(9.0);  // the controller came back late
  r.stage.advance(1e-3, 0);
  EXPECT_EQ(r.stage.controller_since_ns(), 0);
  r.stage.read();
  r.stage.ramp_to_safe();
  while (!r.stage.ramp_step()) {
  }
  EXPECT_EQ(r.io->commands.size(), sent);
  EXPECT_EQ(r.io->reads, reads);
}

}  // namespace
}  // namespace pealab::stages

// The FRF estimator: the FFT against a plain DFT, a known FIR filter from white noise, and the
// closed loop of the linear stage (no hysteresis, no creep, no quantisation) under PID+DOB from a
// multisine run against the analytic T = L / (1 + L): within 1 dB and 5 degrees where the
// coherence is high.
#include "signal/frf.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <numbers>
#include <random>

#include "control/pid_dob.hpp"
#include "experiment/experiment.hpp"

using namespace pealab;
using cd = std::complex<double>;

TEST(Frf, FftEqualsTheDft) {
  std::mt19937_64 rng(3);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<cd> a(64);
  for (auto& v : a) v = {n(rng), n(rng)};
  auto b = a;
  fft(b);
  for (std::size_t k = 0; k < a.size(); ++k) {
    cd s = 0;
    for (std::size_t j = 0; j < a.size(); ++j)
      s += a[j] * std::polar(1.0, -2.0 * std::numbers::pi * static_cast<double>(k * j) / 64.0);
    EXPECT_NEAR(std::abs(b[k] - s), 0.0, 1e-9) << k;
  }
  std::vector<cd> bad(48);
  EXPECT_THROW(fft(bad), std::invalid_argument);
}

TEST(Frf, RecoversAKnownFilterFromWhiteNoise) {
  std::mt19937_64 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  std::vector<double> x(1 << 16), y(x.size());
  for (auto& v : x) v = n(rng);
  for (std::size_t i = 0; i < x.size(); ++i) y[i] = 0.5 * x[i] + 0.25 * (i ? x[i - 1] : 0.0);
  const double fs = 1000.0;
  const auto r = estimate_frf(x, y, fs, 1024);
  ASSERT_GT(r.f.size(), 400u);
  for (std::size_t i = 0; i < r.f.size(); ++i) {
    const cd h = 0.5 + 0.25 * std::polar(1.0, -2.0 * std::numbers::pi * r.f[i] / fs);
    EXPECT_NEAR(r.mag_db[i], 20.0 * std::log10(std::abs(h)), 0.05) << r.f[i];
    EXPECT_NEAR(r.phase_deg[i], std::arg(h) * 180.0 / std::numbers::pi, 0.5) << r.f[i];
    EXPECT_GT(r.coherence[i], 0.999);
  }
}

TEST(Frf, ClosedLoopOfTheLinearStageUnderPidDobMatchesTheAnalyticResponse) {
  ExperimentConfig c;
  c.dt = 2e-4;
  c.settle = 0.5;
  c.duration = 8.0;
  c.backend.quantize = false;
  auto& p = c.backend.plant;
  p[PeaStage::kBwA] = 0.0;  // linear: no hysteresis, no creep
  p[PeaStage::kG1] = 0.0;
  p[PeaStage::kG2] = 0.0;
  c.controller.type = "pid_dob";
  const double fs = 1.0 / c.dt;
  const std::size_t seg = 4096;  // tones on its bins: every segment holds whole periods
  c.reference.type = ReferenceConfig::Type::kMultisine;
  c.reference.offset = 5.0;
  for (int m = 1; m <= 60; m += 2) c.reference.tones.push_back({0.04, fs * m / seg});
  Experiment exp(c);
  ASSERT_EQ(exp.run(), RunStatus::kCompleted);
  const auto& tr = exp.trace();
  const auto t = tr.channel("t"), xd = tr.channel("xd"), x = tr.channel("x");
  std::size_t first = 0;
  while (t[first] < 1.0) ++first;  // past the start-up transient
  const auto r = estimate_frf(xd.subspan(first), x.subspan(first), fs, seg, 80.0);

  // Analytic: with the nominal model equal to the stage the DOB leaves the nominal plant
  // Gn = a / (m s^2 + b s + k) (paper eq. (45)); C = kp + ki / s (kd = 0 in Table 1); the held
  // DAC output adds half a sample of delay. T = C Gn / (1 + C Gn).
  const auto& cp = exp.controller().params();
  const double kp = cp[PidDob::kKp], ki = cp[PidDob::kKi];
  int checked = 0;
  for (std::size_t i = 0; i < r.f.size(); ++i) {
    // Only the excited bins: a Hann window leaks each tone into its neighbours, where H1 then
    // repeats the tone's response rather than measuring its own frequency.
    const double bin = r.f[i] * seg / fs;
    if (std::abs(bin - std::round(bin)) > 1e-9 || static_cast<long>(std::round(bin)) % 2 == 0) continue;
    if (r.coherence[i] < 0.99) continue;
    const cd s(0.0, 2.0 * std::numbers::pi * r.f[i]);
    const cd gn = p[PeaStage::kA] / (p[PeaStage::kM] * s * s + p[PeaStage::kB] * s + p[PeaStage::kK]);
    const cd l = (kp + ki / s) * gn * std::exp(-s * (c.dt / 2.0));
    const cd tf = l / (1.0 + l);
    EXPECT_NEAR(r.mag_db[i], 20.0 * std::log10(std::abs(tf)), 1.0) << r.f[i] << " Hz";
    const double dphi = std::remainder(r.phase_deg[i] - std::arg(tf) * 180.0 / std::numbers::pi, 360.0);
    EXPECT_NEAR(dphi, 0.0, 5.0) << r.f[i] << " Hz";
    ++checked;
  }
  // Measured here: within 0.15 dB and 1.3 degrees from 1.2 to 72 Hz (the loop's resonance near
  // 28 Hz included).
  EXPECT_GE(checked, 25);  // every tone (30 of them) but a few
}

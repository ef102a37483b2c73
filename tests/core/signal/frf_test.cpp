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
#include <algorithm>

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

// A periodic multisine on the period's grid, analysed over whole periods without a window: the
// known filter exactly (no window bias: a Hann window on the same record biases the tone bins),
// and the bins between the tones marked invalid rather than coherent.
TEST(Frf, PeriodicMultisineOverWholePeriodsHasNoWindowBias) {
  const double fs = 5000.0;
  const std::size_t period = 1000;  // 5 Hz grid
  std::vector<double> x(period * 8), y(x.size());
  std::vector<int> tone_bins;
  for (int k = 3; k < 400; k += 7) tone_bins.push_back(k);
  for (std::size_t n = 0; n < x.size(); ++n) {
    double v = 0.0;
    for (int k : tone_bins) v += std::cos(2.0 * std::numbers::pi * k * static_cast<double>(n) / period + 0.3 * k);
    x[n] = v;
  }
  // y = 0.5 x[n] + 0.25 x[n-1] with the periodic extension (steady state).
  for (std::size_t n = 0; n < x.size(); ++n) y[n] = 0.5 * x[n] + 0.25 * x[(n + x.size() - 1) % x.size()];
  const auto r = estimate_periodic(x, y, fs, period, 2000.0);
  EXPECT_EQ(r.method, "periodic");
  ASSERT_EQ(r.f.size(), 400u);  // every bin of the grid up to 2 kHz is reported
  std::size_t valid = 0;
  for (std::size_t i = 0; i < r.f.size(); ++i) {
    const int k = static_cast<int>(std::lround(r.f[i] / 5.0));
    const bool tone = std::find(tone_bins.begin(), tone_bins.end(), k) != tone_bins.end();
    EXPECT_EQ(r.valid[i], tone) << r.f[i];
    if (!tone) continue;
    EXPECT_EQ(r.averages[i], 8);
    ++valid;
    const cd h = 0.5 + 0.25 * std::polar(1.0, -2.0 * std::numbers::pi * r.f[i] / fs);
    EXPECT_NEAR(std::abs(r.h[i] - h), 0.0, 1e-9) << r.f[i];
  }
  EXPECT_EQ(valid, tone_bins.size());  // bins 3 .. 395, all below 2 kHz
  // The same record through Welch (Hann): the tones leak, the estimate is biased.
  const auto w = estimate_frf(x, y, fs, 1024, 2000.0);
  double worst = 0.0;
  for (std::size_t i = 0; i < w.f.size(); ++i)
    if (w.valid[i]) {
      const cd h = 0.5 + 0.25 * std::polar(1.0, -2.0 * std::numbers::pi * w.f[i] / fs);
      worst = std::max(worst, std::abs(w.mag_db[i] - 20.0 * std::log10(std::abs(h))));
    }
  EXPECT_GT(worst, 1e-3);
  // One period: one average, nothing valid.
  const auto one = estimate_periodic(std::span(x).first(period), std::span(y).first(period), fs, period);
  EXPECT_TRUE(std::none_of(one.valid.begin(), one.valid.end(), [](bool v) { return v; }));
  EXPECT_THROW(estimate_periodic(std::span(x).first(10), std::span(y).first(10), fs, period), std::invalid_argument);
}

// A linear chirp 1 - 2000 Hz in 10 s: its low band lies in one Welch segment, so those bins have
// one or two averages (coherence 1 says nothing there) and are not valid.
TEST(Frf, ChirpLowBandHasTooFewAverages) {
  const double fs = 5000.0;
  std::vector<double> x(50000), y(x.size());
  for (std::size_t n = 0; n < x.size(); ++n) {
    const double t = static_cast<double>(n) / fs;
    x[n] = std::sin(2.0 * std::numbers::pi * (1.0 * t + 0.5 * 199.9 * t * t));
    y[n] = n ? 0.7 * x[n] + 0.2 * x[n - 1] : 0.7 * x[n];
  }
  const auto r = estimate_frf(x, y, fs);  // automatic: 8192-sample segments
  bool checked = false;
  for (std::size_t i = 0; i < r.f.size(); ++i) {
    if (r.f[i] > 5.0 && r.f[i] < 20.0) {
      EXPECT_LT(r.averages[i], kMinAverages) << r.f[i];
      EXPECT_FALSE(r.valid[i]) << r.f[i];
      EXPECT_GT(r.coherence[i], 0.99) << "what made it look certain";
      checked = true;
    }
  }
  EXPECT_TRUE(checked);
  // White noise through the same filter: every bin carries every segment.
  std::mt19937_64 rng(9);
  std::normal_distribution<double> nd(0.0, 1.0);
  for (auto& v : x) v = nd(rng);
  for (std::size_t n = 0; n < x.size(); ++n) y[n] = n ? 0.7 * x[n] + 0.2 * x[n - 1] : 0.7 * x[n];
  const auto wn = estimate_frf(x, y, fs, 1024);
  for (std::size_t i = 0; i < wn.f.size(); ++i) {
    EXPECT_GE(wn.averages[i], 90) << wn.f[i];  // 96 segments; a rare low one may fall under 1e-3
    EXPECT_TRUE(wn.valid[i]);
  }
}


// The same sweep with the segment chosen for it (sweep_segment): every bin inside the sweep is
// averaged at least kMinAverages times, valid, and the known filter is recovered there. For the
// sweeps the dashboard offers (2-60 Hz in 5 s, 1-100 Hz in 5 s, 1-2000 Hz in 10 s) it is valid
// in every bin of the sweep, where the default segment leaves (almost) none valid.
TEST(Frf, ChirpWithItsSweepSegmentIsAveragedInEveryBinOfTheSweep) {
  const double fs = 5000.0;
  struct Sweep { double f0, f1, time; };
  for (const Sweep sw : {Sweep{1.0, 2000.0, 10.0}, Sweep{2.0, 60.0, 5.0}, Sweep{1.0, 100.0, 5.0}}) {
    const double rate = (sw.f1 - sw.f0) / sw.time;
    std::vector<double> x(static_cast<std::size_t>(sw.time * fs)), y(x.size());
    for (std::size_t n = 0; n < x.size(); ++n) {
      const double t = static_cast<double>(n) / fs;
      x[n] = std::sin(2.0 * std::numbers::pi * (sw.f0 * t + 0.5 * rate * t * t));
      y[n] = n ? 0.7 * x[n] + 0.2 * x[n - 1] : 0.7 * x[n];
    }
    const std::size_t seg = sweep_segment(fs, rate, x.size());
    EXPECT_LE(std::pow(seg / fs, 2) * rate, 1.0) << sw.f1;
    EXPECT_GT(std::pow(2 * seg / fs, 2) * rate, 1.0) << "the largest such power of two";
    const auto def = estimate_frf(x, y, fs);
    const auto r = estimate_frf(x, y, fs, seg);
    int inside = 0, valid_default = 0, default_bins = 0;
    for (std::size_t i = 0; i < r.f.size(); ++i) {
      // Bins a main lobe (2 bins) inside the sweep's ends.
      if (r.f[i] < sw.f0 + 2.0 * fs / seg || r.f[i] > sw.f1 - 2.0 * fs / seg) continue;
      ++inside;
      EXPECT_GE(r.averages[i], kMinAverages) << sw.f1 << " Hz sweep, bin " << r.f[i];
      EXPECT_TRUE(r.valid[i]) << sw.f1 << " Hz sweep, bin " << r.f[i];
      const std::complex<double> exact =
          0.7 + 0.2 * std::exp(std::complex<double>(0.0, -2.0 * std::numbers::pi * r.f[i] / fs));
      EXPECT_NEAR(r.mag_db[i], 20.0 * std::log10(std::abs(exact)), 0.05) << r.f[i];
    }
    EXPECT_GE(inside, 8) << sw.f1;
    for (std::size_t i = 0; i < def.f.size(); ++i) {
      default_bins += def.f[i] > sw.f0 && def.f[i] < sw.f1;
      valid_default += def.valid[i] && def.f[i] > sw.f0 && def.f[i] < sw.f1;
    }
    EXPECT_LT(10 * valid_default, default_bins) << "the default segment of a " << sw.f1 << " Hz sweep";
  }
  EXPECT_EQ(sweep_segment(fs, 0.0, 50000), 8192u) << "not a sweep: the default (a quarter of the record)";
}

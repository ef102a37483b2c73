#include "experiment/config_warnings.hpp"

#include "common/number_text.hpp"
#include "experiment/reference_period.hpp"

#include <algorithm>
#include <cmath>
#include <sstream>

namespace pealab {

namespace {
// Warnings show 6 significant digits.
std::string num6(double v) { return num(v, 6); }

// Lowest and highest xd the reference asks for (a bound for multisines: every tone at its peak).
std::pair<double, double> reference_span(const ReferenceConfig& r) {
  using T = ReferenceConfig::Type;
  switch (r.type) {
    case T::kSine:
    case T::kTriangle:
    case T::kChirp: return {r.offset - r.amplitude, r.offset + r.amplitude};
    case T::kMultisine: {
      double a = 0.0;
      for (const auto& t : r.tones) a += t.amplitude;
      return {r.offset - a, r.offset + a};
    }
    case T::kStep: return {std::min(r.initial, r.final_value), std::max(r.initial, r.final_value)};
    case T::kSamples: {
      if (r.values.empty()) return {0.0, 0.0};
      const auto [lo, hi] = std::minmax_element(r.values.begin(), r.values.end());
      return {*lo, *hi};
    }
  }
  return {0.0, 0.0};
}

// The field whose value sets the span (for the message's pointer).
std::string span_field(const ReferenceConfig& r) {
  using T = ReferenceConfig::Type;
  switch (r.type) {
    case T::kStep: return "reference.final";
    case T::kSamples: return "reference.values";
    case T::kMultisine: return "reference.offset";
    default: return "reference.amplitude";
  }
}
}  // namespace

double reference_period(const ReferenceConfig& r) noexcept {
  using T = ReferenceConfig::Type;
  if ((r.type == T::kSine || r.type == T::kTriangle) && r.frequency > 0) return 1.0 / r.frequency;
  if (r.type != T::kMultisine) return 0.0;
  double f = 0.0;
  for (const auto& t : r.tones)
    if (t.frequency > 0 && (f == 0.0 || t.frequency < f)) f = t.frequency;
  return f > 0 ? 1.0 / f : 0.0;
}

std::vector<ConfigWarning> config_warnings(const ExperimentConfig& cfg) {
  std::vector<ConfigWarning> out;
  const ReferenceConfig& r = cfg.reference;
  using T = ReferenceConfig::Type;

  // Sampling theorem: a tone at or above 1/(2 dt) aliases; the loop sees another frequency.
  const double nyquist = 0.5 / cfg.dt;
  const auto check_f = [&](double f, const std::string& field) {
    if (f >= nyquist)
      out.push_back({"nyquist", field,
                     num6(f) + " Hz is at or above the Nyquist frequency 1/(2 dt) = " + num6(nyquist) +
                         " Hz: the sampled reference aliases"});
  };
  if (r.type == T::kSine || r.type == T::kTriangle) check_f(r.frequency, "reference.frequency");
  if (r.type == T::kChirp) {
    check_f(r.frequency, "reference.f0");
    check_f(r.frequency_end, "reference.f1");
  }
  if (r.type == T::kMultisine)
    for (std::size_t i = 0; i < r.tones.size(); ++i)
      check_f(r.tones[i].frequency, "reference.tones[" + std::to_string(i) + "].frequency");

  // A structural mode above Nyquist is simulated exactly, but the sampled loop sees it folded
  // to another frequency: legal (a real stage may have one), worth saying.
  if (cfg.backend.resonance.enabled() && cfg.backend.resonance.freq_hz >= nyquist)
    out.push_back({"nyquist", "backend.resonance.freq_hz",
                   num6(cfg.backend.resonance.freq_hz) + " Hz is at or above the Nyquist frequency 1/(2 dt) = " +
                       num6(nyquist) + " Hz: the sampled loop sees the mode aliased"});

  // Metrics over part of a cycle depend on where the window falls in it (a 4-5 s window at
  // 0.1 Hz sees a tenth of a period): say so, and how to make the window follow the period.
  if (const double period = reference_period(r); period > 0) {
    const double from = std::max(cfg.metrics.from, 0.0), to = std::min(cfg.metrics.to, cfg.duration);
    if (to - from < period * (1 - 1e-9))
      out.push_back({"short_window", "metrics",
                     "the metrics window [" + num6(from) + ", " + num6(to) + ") s is " + num6(to - from) +
                         " s, shorter than one period of the reference (" + num6(period) + " s at " + num6(1.0 / period) +
                         " Hz): the metrics see part of a cycle; \"metrics\": {\"periods\": 1} (or more) measures whole ones"});
  }

  const auto [lo, hi] = reference_span(r);
  const auto& p = cfg.backend.plant;
  // Static stroke: dp u over the DAC range, dp = a/k (plant-and-paper.md §1).
  const double dp = p[PeaStage::kA] / p[PeaStage::kK];
  const double s_lo = std::min(dp * p[PeaStage::kUMin], dp * p[PeaStage::kUMax]);
  const double s_hi = std::max(dp * p[PeaStage::kUMin], dp * p[PeaStage::kUMax]);
  std::string span = "[";  // built by appends: GCC 12 warns (-Wrestrict, falsely) on "[" + std::string
  span += num6(lo);
  span += ", ";
  span += num6(hi);
  span += "] um";
  if (lo < s_lo || hi > s_hi)
    out.push_back({"stroke", span_field(r),
                   "the reference spans " + span + ", beyond the stage's static stroke [" + num6(s_lo) + ", " +
                       num6(s_hi) + "] um (a/k times the DAC range): the input will saturate"});
  if (lo < p[PeaStage::kXMin] || hi > p[PeaStage::kXMax])
    out.push_back({"sensor_range", span_field(r),
                   "the reference spans " + span + ", beyond the sensor range [" + num6(p[PeaStage::kXMin]) + ", " +
                       num6(p[PeaStage::kXMax]) + "] um: the measurement clips there"});
  return out;
}

}  // namespace pealab

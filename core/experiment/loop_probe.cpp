#include "experiment/loop_probe.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

#include "experiment/stage_variants.hpp"

namespace pealab {

namespace {
constexpr double kPeriod = 0.2;       // s: a 5 Hz grid
constexpr double kFMax = 2400.0;      // Hz: below Nyquist at 5 kHz
constexpr double kRms = 0.02;         // V, the whole probe
constexpr double kHold = 5.0;         // um: mid-stroke, the sines' offset
constexpr double kPeriods = 10.0;     // analysed
}  // namespace

ExcitationConfig multisine_probe(double period, double f_max, double rms, ExcitationConfig::At at) {
  if (!(period > 0.0) || !(f_max > 0.0) || !(rms > 0.0)) throw std::invalid_argument("multisine_probe: bad arguments");
  ExcitationConfig e;
  e.at = at;
  e.signal.type = ReferenceConfig::Type::kMultisine;
  e.signal.offset = 0.0;
  e.signal.period = period;
  const int n = static_cast<int>(std::floor(f_max * period + 1e-9));
  const double a = rms * std::sqrt(2.0 / n);  // n tones of amplitude a: rms a sqrt(n/2)
  for (int k = 1; k <= n; ++k) {  // Schroeder's phases: a flat spectrum with a low crest factor
    const double ph = std::remainder(-std::numbers::pi * k * (k - 1) / n, 2.0 * std::numbers::pi);
    e.signal.tones.push_back({a, k / period, ph});
  }
  return e;
}

ExperimentConfig loop_probe_config() {
  ExperimentConfig c;
  c.name = "loop probe";
  c.scenario = std::string(kLoopProbeId);
  c.settle = 1.0;
  c.duration = kPeriod * (kPeriods + 1.0);
  c.reference.type = ReferenceConfig::Type::kStep;  // held: initial = final
  c.reference.initial = c.reference.final_value = kHold;
  c.reference.time = 0.0;
  c.excitation = multisine_probe(kPeriod, kFMax, kRms, ExcitationConfig::At::kU);
  c.metrics.from = kPeriod;  // the first period is the probe's start-up
  c.metrics.to = c.duration;
  return c;
}

double probe_ms_db(const Experiment& exp) {
  if (exp.status() != RunStatus::kCompleted) return INFINITY;
  try {
    const auto a = exp.loop_response();
    if (!a || !std::isfinite(a->loop.margins.ms_db)) return INFINITY;
    return a->loop.margins.ms_db;
  } catch (const std::invalid_argument&) {
    return INFINITY;
  }
}

std::optional<ProbeAnalysis> probe_loop(std::string_view type, std::span<const double> params, std::string_view stage) {
  ExperimentConfig c = loop_probe_config();
  apply_stage_variant(c.backend, stage);
  c.controller.type = std::string(type);
  c.controller.params.assign(params.begin(), params.end());
  Experiment exp(c);
  if (exp.run() != RunStatus::kCompleted) return std::nullopt;
  return exp.loop_response();
}

}  // namespace pealab

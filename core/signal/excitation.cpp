#include "signal/excitation.hpp"

#include <cmath>
#include <complex>
#include <numbers>

namespace pealab {

namespace {
std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}
// (0, 1]: never 0, so log() below is finite.
double unit(std::uint64_t bits) noexcept { return (static_cast<double>(bits >> 11) + 1.0) * 0x1.0p-53; }
// A salt so the probe's noise is not the sensor noise's stream (that one is mt19937_64(seed)).
constexpr std::uint64_t kSalt = 0x70726f6265ULL;  // "probe"
}  // namespace

double sweep_rate(const ReferenceConfig& r) noexcept {
  if (r.type != ReferenceConfig::Type::kChirp || !(r.sweep_time > 0.0)) return 0.0;
  return std::abs(r.frequency_end - r.frequency) / r.sweep_time;
}

const char* to_string(ExcitationConfig::At at) noexcept {
  switch (at) {
    case ExcitationConfig::At::kU: return "u";
    case ExcitationConfig::At::kY: return "y";
    case ExcitationConfig::At::kNone: break;
  }
  return "";
}

std::int64_t ExcitationConfig::period_samples(double dt) const noexcept {
  if (noise || signal.type != ReferenceConfig::Type::kMultisine || !(signal.period > 0.0) || !(dt > 0.0)) return 0;
  return std::llround(signal.period / dt);
}

Excitation::Excitation(const ExcitationConfig& cfg, double dt, std::uint64_t seed)
    : cfg_(cfg), ref_(cfg.signal), dt_(dt), seed_(splitmix64(seed ^ kSalt)) {
  const auto n = cfg.period_samples(dt);
  if (n <= 0 || n > 100'000'000) return;
  // offset - sum A cos(w k dt + phase), each tone's phasor advanced by e^{i w dt} per sample (its
  // rounding drift over a period of n samples is ~n 1e-16, far below any quantiser).
  period_.assign(static_cast<std::size_t>(n), cfg.signal.offset);
  for (const Tone& t : cfg.signal.tones) {
    const std::complex<double> step = std::polar(1.0, 2.0 * std::numbers::pi * t.frequency * dt);
    std::complex<double> z = std::polar(1.0, t.phase);
    for (auto& v : period_) {
      v -= t.amplitude * z.real();
      z *= step;
    }
  }
}

double Excitation::at_sample(std::int64_t k) const noexcept {
  if (k < 0 || !cfg_.enabled()) return 0.0;
  if (cfg_.noise) {  // Box-Muller from two counter-based uniforms
    const std::uint64_t h = splitmix64(seed_ ^ static_cast<std::uint64_t>(k));
    const double u1 = unit(h), u2 = unit(splitmix64(h));
    return cfg_.noise_std * std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
  }
  if (!period_.empty()) return period_[static_cast<std::size_t>(k % static_cast<std::int64_t>(period_.size()))];
  return ref_.at(static_cast<double>(k) * dt_).xd;
}

}  // namespace pealab

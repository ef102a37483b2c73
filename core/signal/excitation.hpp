#pragma once
// A probe signal added to a closed loop to measure it from data (Simulink's frestimate with an
// injection point): at the plant input (V, added to the command before the DAC) or at the plant
// output (um, added to the measurement the controller sees). Its waveform is any reference type
// (a bin-synchronous multisine for the loop's S, T and margins; a chirp; ...) or white noise.
// The probe is off during the settle phase (t < 0) and starts with the run at t = 0.
#include <cstdint>
#include <vector>

#include "signal/reference.hpp"

namespace pealab {

/// Where a probe enters the loop, and its waveform.
struct ExcitationConfig {
  enum class At { kNone, kU, kY };
  At at = At::kNone;  ///< kNone: no probe (the default)
  /// The waveform: a reference (its `offset` is part of the probe; the JSON edge defaults it to
  /// 0), unless `noise`.
  ReferenceConfig signal;
  bool noise = false;      ///< white Gaussian noise instead of `signal`
  double noise_std = 0.0;  ///< V at u, um at y: the noise's standard deviation
  bool enabled() const noexcept { return at != At::kNone; }
  /// The declared period in samples of dt when the probe is a periodic multisine, else 0.
  std::int64_t period_samples(double dt) const noexcept;
};

/// A chirp's sweep rate |f1 - f0| / sweep_time (Hz/s); 0 for any other waveform. Welch's
/// automatic segment for a swept record follows it (signal/frf.hpp: sweep_segment).
double sweep_rate(const ReferenceConfig& r) noexcept;

/// "u" / "y" / "" (none).
const char* to_string(ExcitationConfig::At at) noexcept;

/// The probe's value at sample k (t = k dt), a pure function of k: the same value whatever order
/// or how often it is asked (the noise is counter-based, splitmix64 of (seed, k)), so a delayed
/// injection can look ahead. A periodic multisine is tabulated over one period at construction
/// (every tone by phasor rotation, so a 480-tone probe costs one table lookup per sample instead
/// of 480 cosines) and is periodic to the last bit. Allocation-free after construction.
class Excitation {
 public:
  Excitation(const ExcitationConfig& cfg, double dt, std::uint64_t seed);
  /// 0 for k < 0 (the settle phase).
  double at_sample(std::int64_t k) const noexcept;
  const ExcitationConfig& config() const noexcept { return cfg_; }

 private:
  ExcitationConfig cfg_;
  Reference ref_;
  double dt_;
  std::uint64_t seed_;
  std::vector<double> period_;  // one period of a periodic multisine (empty otherwise)
};

}  // namespace pealab

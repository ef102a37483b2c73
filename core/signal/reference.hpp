#pragma once
// Reference trajectories xd(t) with analytic first and second derivatives where they exist.
// Convention (plant-and-paper.md §4, §7): for t < 0 every reference holds its t = 0 value (the settle phase).
#include <cstddef>
#include <vector>

namespace pealab {

/// Desired position and its derivatives at one instant (um, um/s, um/s^2).
struct Setpoint {
  double xd = 0.0;
  double xd_dot = 0.0;
  double xd_ddot = 0.0;
};

/// One cosine component of a multisine: amplitude cos(2 pi frequency t + phase).
struct Tone {
  double amplitude = 0.0;  ///< um
  double frequency = 0.0;  ///< Hz
  double phase = 0.0;      ///< rad (0: every tone starts at its lowest point, as the hybrid test)
};

/// Typed description of a reference (validated at the JSON edge).
struct ReferenceConfig {
  enum class Type { kSine, kMultisine, kStep, kTriangle, kChirp, kSamples };
  Type type = Type::kSine;
  double amplitude = 2.0;   ///< um (sine, triangle, chirp)
  double frequency = 1.0;   ///< Hz (sine, triangle); chirp start frequency
  /// Hz, chirp end frequency: past the reference stage's first mode (sqrt(k) = 174.7 rad/s, 27.8 Hz,
  /// k = 30515 1/s^2 in core/plant/pea_stage.cpp), so a default sweep shows the mode and the roll-off.
  double frequency_end = 100.0;
  double sweep_time = 5.0;  ///< s, chirp sweep duration (frequency_end is held afterwards)
  double offset = 5.0;      ///< um
  std::vector<Tone> tones;  ///< multisine components
  /// Multisine: the declared period (s) when every tone is a whole multiple of 1/period, so the
  /// signal repeats exactly and a frequency response can be taken over whole periods without a
  /// window (signal/frf: estimate_periodic). 0 = not declared (analysed with Welch's method).
  /// Checked at the JSON edge (each frequency x period an integer, period a whole number of dt).
  double period = 0.0;
  double initial = 3.0;     ///< um, step value before `time`
  double final_value = 7.0; ///< um, step value from `time` on
  double time = 0.0;        ///< s, step time
  double sample_dt = 1e-3;  ///< s, samples reference spacing
  std::vector<double> values;  ///< samples reference values (um), held between samples
};

/// Evaluates a ReferenceConfig. Built once per run; `at()` is allocation-free.
class Reference {
 public:
  explicit Reference(ReferenceConfig cfg);
  /// xd, xd', xd'' at time t (s).
  Setpoint at(double t) const noexcept;
  const ReferenceConfig& config() const noexcept { return cfg_; }

 private:
  Setpoint eval(double t) const noexcept;  // t >= 0
  ReferenceConfig cfg_;
};

}  // namespace pealab

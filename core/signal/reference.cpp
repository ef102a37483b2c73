#include "signal/reference.hpp"

#include <cmath>
#include <numbers>
#include <utility>

namespace pealab {

namespace {
constexpr double kTwoPi = 2.0 * std::numbers::pi;
}

Reference::Reference(ReferenceConfig cfg) : cfg_(std::move(cfg)) {}

Setpoint Reference::at(double t) const noexcept {
  if (t < 0.0) {  // settle phase: hold the t = 0 value at rest
    Setpoint s = eval(0.0);
    return {s.xd, 0.0, 0.0};
  }
  return eval(t);
}

Setpoint Reference::eval(double t) const noexcept {
  using T = ReferenceConfig::Type;
  const auto& c = cfg_;
  switch (c.type) {
    case T::kSine: {  // offset - A cos(2 pi f t): starts at rest at its lowest point
      const double w = kTwoPi * c.frequency;
      const double cs = std::cos(w * t), sn = std::sin(w * t);
      return {c.offset - c.amplitude * cs, c.amplitude * w * sn, c.amplitude * w * w * cs};
    }
    case T::kMultisine: {
      Setpoint s{c.offset, 0.0, 0.0};
      for (const Tone& tone : c.tones) {
        const double w = kTwoPi * tone.frequency;
        const double cs = std::cos(w * t + tone.phase), sn = std::sin(w * t + tone.phase);
        s.xd -= tone.amplitude * cs;
        s.xd_dot += tone.amplitude * w * sn;
        s.xd_ddot += tone.amplitude * w * w * cs;
      }
      return s;
    }
    case T::kStep:  // derivatives are zero away from the jump (the jump itself has none)
      return {t < c.time ? c.initial : c.final_value, 0.0, 0.0};
    case T::kTriangle: {  // lowest at t = 0, rises to offset + A at half a period
      const double ph = c.frequency * t - std::floor(c.frequency * t);  // [0, 1)
      const double slope = 4.0 * c.amplitude * c.frequency;
      if (ph < 0.5) return {c.offset - c.amplitude + slope * ph / c.frequency, slope, 0.0};
      return {c.offset + c.amplitude - slope * (ph - 0.5) / c.frequency, -slope, 0.0};
    }
    case T::kChirp: {  // linear sweep f0 -> f1 over sweep_time, then f1 held
      const double f0 = c.frequency, f1 = c.frequency_end, T_s = c.sweep_time;
      double theta, dtheta, ddtheta;
      if (t <= T_s) {
        const double rate = (f1 - f0) / T_s;
        theta = kTwoPi * (f0 * t + 0.5 * rate * t * t);
        dtheta = kTwoPi * (f0 + rate * t);
        ddtheta = kTwoPi * rate;
      } else {
        theta = kTwoPi * (0.5 * (f0 + f1) * T_s + f1 * (t - T_s));
        dtheta = kTwoPi * f1;
        ddtheta = 0.0;
      }
      const double cs = std::cos(theta), sn = std::sin(theta);
      return {c.offset - c.amplitude * cs, c.amplitude * sn * dtheta,
              c.amplitude * (cs * dtheta * dtheta + sn * ddtheta)};
    }
    case T::kSamples: {  // held between samples; derivatives from central differences of the samples
      const auto n = c.values.size();
      if (n == 0) return {};
      // t is k*dt in floating point: a relative nudge keeps k*dt == i*sample_dt on sample i.
      const double pos = t / c.sample_dt * (1.0 + 1e-12);
      if (pos >= static_cast<double>(n - 1)) return {c.values[n - 1], 0.0, 0.0};  // held at the end
      const auto i = static_cast<std::size_t>(pos);
      const auto val = [&](std::ptrdiff_t j) {
        if (j < 0) j = 0;
        if (j >= static_cast<std::ptrdiff_t>(n)) j = static_cast<std::ptrdiff_t>(n) - 1;
        return c.values[static_cast<std::size_t>(j)];
      };
      const auto ii = static_cast<std::ptrdiff_t>(i);
      const double h = c.sample_dt;
      return {c.values[i], (val(ii + 1) - val(ii - 1)) / (2.0 * h),
              (val(ii + 1) - 2.0 * val(ii) + val(ii - 1)) / (h * h)};
    }
  }
  return {};
}

}  // namespace pealab

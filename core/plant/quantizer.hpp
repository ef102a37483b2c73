#pragma once
#include <cmath>

namespace pealab {

/// Uniform converter over [lo, hi] with 2^bits codes: round half up, then clamp (plant-and-paper.md §2).
///   Q(v) = clamp(floor((v - lo)/q + 0.5), 0, 2^bits - 1) * q + lo,   q = (hi - lo)/(2^bits - 1)
class Quantizer {
 public:
  Quantizer(double lo, double hi, int bits, bool enabled = true) noexcept
      : lo_(lo), hi_(hi), codes_(std::ldexp(1.0, bits) - 1.0), q_((hi - lo) / codes_), enabled_(enabled) {}

  /// Quantised and clamped value; with quantisation off, only the clamp applies.
  double operator()(double v) const noexcept {
    if (!enabled_) return v < lo_ ? lo_ : (v > hi_ ? hi_ : v);
    return value(code(v));
  }
  /// The converter code of v: floor((v - lo)/q + 0.5) clamped to [0, 2^bits - 1] (NaN -> 0).
  /// A hardware link sends this code; value(code(v)) is bit for bit operator()(v).
  double code(double v) const noexcept {
    double c = std::floor((v - lo_) / q_ + 0.5);
    if (!(c >= 0.0)) c = 0.0;  // also catches NaN
    if (c > codes_) c = codes_;
    return c;
  }
  /// The value of a code: lo + code q.
  double value(double code) const noexcept { return lo_ + code * q_; }
  /// The last code, 2^bits - 1.
  double max_code() const noexcept { return codes_; }
  double step() const noexcept { return q_; }
  double lo() const noexcept { return lo_; }
  double hi() const noexcept { return hi_; }

 private:
  double lo_, hi_, codes_, q_;
  bool enabled_;
};

}  // namespace pealab

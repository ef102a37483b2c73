#pragma once
// A calibrated converter's codes <-> volts with core's Quantizer arithmetic (plant-and-paper.md §2), so a
// code sent over a link means bit for bit what the in-process simulation computes.
#include <cmath>
#include <cstdint>
#include <stdexcept>

#include "plant/quantizer.hpp"
#include "stages/stage_config.hpp"

namespace pealab::stages::udp {

class CodeConverter {
 public:
  explicit CodeConverter(const Converter& c)
      : q_((check(c), c.v_min), c.v_max, c.bits, true) {}

  /// The code of v volts: round half up, clamped to [0, 2^bits - 1] (NaN -> 0).
  std::uint32_t code(double v) const noexcept { return static_cast<std::uint32_t>(q_.code(v)); }
  /// The volts of a code (codes beyond the last are clamped to it).
  double volts(std::uint32_t c) const noexcept {
    const double d = static_cast<double>(c);
    return q_.value(d > q_.max_code() ? q_.max_code() : d);
  }
  /// volts(code(v)): what the converter makes of v.
  double quantize(double v) const noexcept { return q_(v); }
  /// The code nearest v whose volts lie in [lo, hi] (stepped toward the inside); nullopt-like
  /// max_code() + 1 when there is none.
  std::uint32_t code_within(double v, double lo, double hi) const noexcept {
    std::uint32_t c = code(v);
    while (c > 0 && volts(c) > hi) --c;
    while (c < max_code() && volts(c) < lo) ++c;
    const double x = volts(c);
    return x >= lo && x <= hi ? c : max_code() + 1;
  }
  std::uint32_t max_code() const noexcept { return static_cast<std::uint32_t>(q_.max_code()); }
  /// The first or last code: a reading there is clipped, not measured.
  bool at_rail(std::uint32_t c) const noexcept { return c == 0 || c >= max_code(); }

 private:
  static void check(const Converter& c) {
    if (c.bits < 1 || c.bits > 32) throw std::invalid_argument("converter bits must be in 1..32");
    if (!(c.v_max > c.v_min)) throw std::invalid_argument("converter v_max must be greater than v_min");
  }
  Quantizer q_;
};

}  // namespace pealab::stages::udp

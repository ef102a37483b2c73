#pragma once
// A calibrated converter's codes <-> volts with core's Quantizer arithmetic (plant-and-paper.md §2), so a
// code sent over a link means bit for bit what the in-process simulation computes.
#include <cstdint>
#include <stdexcept>

#include "plant/quantizer.hpp"
#include "stages/stage_config.hpp"

namespace pealab::hil {

class CodeConverter {
 public:
  explicit CodeConverter(const stages::Converter& c)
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
  std::uint32_t max_code() const noexcept { return static_cast<std::uint32_t>(q_.max_code()); }

 private:
  static void check(const stages::Converter& c) {
    if (c.bits < 1 || c.bits > 32) throw std::invalid_argument("converter bits must be in 1..32");
    if (!(c.v_max > c.v_min)) throw std::invalid_argument("converter v_max must be greater than v_min");
  }
  Quantizer q_;
};

}  // namespace pealab::hil

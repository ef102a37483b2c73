#pragma once

namespace pealab {

/// Rate-independent Bouc-Wen hysteresis in Rakotondrabe's form, w' = A*dp*u' - B*|u'|*w - G*u'*|w|,
/// updated exactly for a staircase (ZOH) input: w only jumps at the sample instants (plant-and-paper.md §2).
class BoucWenHysteresis {
 public:
  BoucWenHysteresis(double A, double B, double G, double dp) noexcept : Ad_(A * dp), B_(B), G_(G) {}

  /// Resets to the virgin state w = 0.
  void reset(double w = 0.0) noexcept { w_ = w; }

  /// Applies an input increment du (V) along its path; returns the new w (um).
  double apply(double du) noexcept;

  double w() const noexcept { return w_; }
  /// Saturation level A*dp/(B+G) (um) reached after a long monotone input.
  double saturation() const noexcept { return Ad_ / (B_ + G_); }

 private:
  double Ad_, B_, G_;
  double w_ = 0.0;
};

}  // namespace pealab

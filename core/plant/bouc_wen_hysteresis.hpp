#pragma once
#include <cmath>

namespace pealab {

/// Rate-independent Bouc-Wen hysteresis in Rakotondrabe's form, w' = A*dp*u' - B*|u'|*w - G*u'*|w|,
/// updated exactly for a staircase (ZOH) input: w only jumps at the sample instants (plant-and-paper.md §2).
class BoucWenHysteresis {
 public:
  BoucWenHysteresis(double A, double B, double G, double dp) noexcept;

  /// Resets to the virgin state w = 0.
  void reset(double w = 0.0) noexcept { w_ = w; }

  /// Applies an input increment du (V) along its path; returns the new w (um).
  double apply(double du) noexcept;

  double w() const noexcept { return w_; }
  /// Saturation level A*dp/(B+G) (um) reached after a long monotone input.
  double saturation() const noexcept { return Ad_ / (B_ + G_); }

 private:
  double Ad_, B_, G_;
  // Per side of w = 0, the rate k of dw/dp = s Ad - k w (k_o = B - G against the sign of w, k_s =
  // B + G with it) and the fixed point Ad/k (w_inf = s Ad/k = +-(Ad/k) exactly): set once.
  double k_o_, k_s_, winf_o_, winf_s_;
  double w_ = 0.0;
};

// Inline: the step loop calls it every sample (a call there spills the loop's live registers).
// Solution after path length L of dw/dp = s*Ad - k*w from w0: w_inf + (w0 - w_inf)*exp(-k*L),
// in the expm1 form for accuracy with ~1e-4 V increments; k -> 0 gives the linear limit.
// w_inf = s*Ad/k is passed in (the sign flip of a quotient is exact, so it is computed once).
inline double bouc_wen_relax(double w0, double s_Ad, double k, double w_inf, double L) noexcept {
  if (k == 0.0) return w0 + s_Ad * L;
  if (w_inf == w0) return w0;  // at the fixed point (also avoids 0 * inf for k < 0)
  return w0 - (w_inf - w0) * std::expm1(-k * L);
}

// Along the increment, with s = sign(du) and path p in [0, |du|]: dw/dp = s*Ad - B*w - s*G*|w|,
// linear in w on each side of w = 0, so each side is solved in closed form (plant-and-paper.md §2).
inline double BoucWenHysteresis::apply(double du) noexcept {
  if (du == 0.0) return w_;
  const bool up = du > 0.0;
  const double s = up ? 1.0 : -1.0;
  double L = std::abs(du);
  if (s * w_ < 0.0) {  // moving against the sign of w: w is driven through 0 with rate B - G
    // Path length needed to reach w = 0 (infinite if the drive cannot get there).
    double L_star;
    // Most increments are far shorter than the way to w = 0: then L_star >= L is decided
    // without log1p (ln(1 + a) >= a/(1 + a) for a >= 0; the factor 1 - 1e-9 covers every
    // rounding of both sides many times over, so the branch taken is the one log1p would take).
    if (k_o_ > 0.0 && Ad_ > 0.0) {
      const double a = std::abs(w_) * k_o_ / Ad_;
      if (a * (1.0 - 1e-9) >= (L * k_o_) * (1.0 + a)) {
        w_ = bouc_wen_relax(w_, s * Ad_, k_o_, up ? winf_o_ : -winf_o_, L);
        return w_;
      }
    }
    if (Ad_ == 0.0) L_star = INFINITY;
    else if (k_o_ == 0.0) L_star = std::abs(w_) / Ad_;
    else {
      const double arg = std::abs(w_) * k_o_ / Ad_;
      L_star = arg > -1.0 ? std::log1p(arg) / k_o_ : INFINITY;
    }
    if (L_star >= L) {
      w_ = bouc_wen_relax(w_, s * Ad_, k_o_, up ? winf_o_ : -winf_o_, L);
      return w_;
    }
    w_ = 0.0;
    L -= L_star;
  }
  w_ = bouc_wen_relax(w_, s * Ad_, k_s_, up ? winf_s_ : -winf_s_, L);  // same side (s*w >= 0)
  return w_;
}

}  // namespace pealab

#include "plant/bouc_wen_hysteresis.hpp"

#include <cmath>

namespace pealab {

namespace {
// Solution after path length L of dw/dp = s*Ad - k*w from w0: w_inf + (w0 - w_inf)*exp(-k*L),
// in the expm1 form for accuracy with ~1e-4 V increments; k -> 0 gives the linear limit.
double relax(double w0, double s_Ad, double k, double L) noexcept {
  if (k == 0.0) return w0 + s_Ad * L;
  const double w_inf = s_Ad / k;
  if (w_inf == w0) return w0;  // at the fixed point (also avoids 0 * inf for k < 0)
  return w0 - (w_inf - w0) * std::expm1(-k * L);
}
}  // namespace

// Along the increment, with s = sign(du) and path p in [0, |du|]: dw/dp = s*Ad - B*w - s*G*|w|,
// linear in w on each side of w = 0, so each side is solved in closed form (plant-and-paper.md §2).
double BoucWenHysteresis::apply(double du) noexcept {
  if (du == 0.0) return w_;
  const double s = du > 0.0 ? 1.0 : -1.0;
  double L = std::abs(du);
  if (s * w_ < 0.0) {  // moving against the sign of w: w is driven through 0 with rate B - G
    const double k_o = B_ - G_;
    // Path length needed to reach w = 0 (infinite if the drive cannot get there).
    double L_star;
    if (Ad_ == 0.0) L_star = INFINITY;
    else if (k_o == 0.0) L_star = std::abs(w_) / Ad_;
    else {
      const double arg = std::abs(w_) * k_o / Ad_;
      L_star = arg > -1.0 ? std::log1p(arg) / k_o : INFINITY;
    }
    if (L_star >= L) {
      w_ = relax(w_, s * Ad_, k_o, L);
      return w_;
    }
    w_ = 0.0;
    L -= L_star;
  }
  w_ = relax(w_, s * Ad_, B_ + G_, L);  // same side (s*w >= 0)
  return w_;
}

}  // namespace pealab

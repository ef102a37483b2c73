#pragma once
// Prandtl-Ishlinskii (PI) hysteresis model and its exact inverse (Krejci & Kuhnen 2001;
// Kuhnen & Janocha, "Inverse feedforward controller for complex hysteretic nonlinearities"):
//   play operator   z_r[v](k) = max(v(k) - r, min(v(k) + r, z_r(k-1)))
//   model           x = x0 + sum_{i=0}^{n} w_i z_{r_i}[u],   r_0 = 0 < r_1 < ... < r_n
//   inverse         u = sum_{i=0}^{n} w'_i z_{r'_i}[x - x0]  with
//     w'_0 = 1/w_0,  w'_i = -w_i / ((w_0 + ... + w_i)(w_0 + ... + w_{i-1})),
//     r'_i = sum_{j=0}^{i} w_j (r_i - r_j)
// which exists while every partial sum w_0 + ... + w_i stays positive (the loop's slopes).
#include <algorithm>
#include <array>
#include <cstddef>

namespace pi_hysteresis {

constexpr std::size_t kMaxOperators = 8;  ///< operators beyond the linear one (r_0 = 0)

/// A bank of play operators with thresholds r[0..n] and weights w[0..n]; real-time safe.
struct PlayBank {
  std::size_t n = 0;                               ///< operators beyond r_0
  std::array<double, kMaxOperators + 1> r{}, w{}, z{};

  /// All operators at rest at input v (z_r = v).
  void rest(double v) { z.fill(v); }
  /// One sample: updates the operators with input v and returns sum w_i z_i.
  double step(double v) {
    double out = 0.0;
    for (std::size_t i = 0; i <= n; ++i) {
      z[i] = std::max(v - r[i], std::min(v + r[i], z[i]));
      out += w[i] * z[i];
    }
    return out;
  }
};

/// The inverse bank of `m` (same n); returns false if a partial weight sum is not positive.
inline bool invert(const PlayBank& m, PlayBank& inv) {
  inv.n = m.n;
  double sum_prev = 0.0;
  for (std::size_t i = 0; i <= m.n; ++i) {
    const double sum = sum_prev + m.w[i];
    if (!(sum > 0.0)) return false;
    inv.w[i] = i == 0 ? 1.0 / m.w[0] : -m.w[i] / (sum * sum_prev);
    double ri = 0.0;
    for (std::size_t j = 0; j <= i; ++j) ri += m.w[j] * (m.r[i] - m.r[j]);
    inv.r[i] = ri;
    sum_prev = sum;
  }
  return true;
}

}  // namespace pi_hysteresis

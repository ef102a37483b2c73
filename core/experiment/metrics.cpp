#include "experiment/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

Metrics compute_metrics(std::span<const double> t, std::span<const double> xd,
                        std::span<const double> x, std::span<const double> u, double from,
                        double to) noexcept {
  Metrics m;
  double sum_e2 = 0.0, sum_u2 = 0.0;
  double xd_lo = INFINITY, xd_hi = -INFINITY;
  bool have_prev = false;
  double u_prev = 0.0;
  const std::size_t n = std::min({t.size(), xd.size(), x.size(), u.size()});
  for (std::size_t i = 0; i < n; ++i) {
    if (t[i] < from || t[i] >= to) continue;
    const double e = x[i] - xd[i];
    sum_e2 += e * e;
    m.e_max = std::max(m.e_max, std::abs(e));
    sum_u2 += u[i] * u[i];
    if (have_prev) m.du_max = std::max(m.du_max, std::abs(u[i] - u_prev));
    u_prev = u[i];
    have_prev = true;
    xd_lo = std::min(xd_lo, xd[i]);
    xd_hi = std::max(xd_hi, xd[i]);
    ++m.samples;
  }
  if (m.samples == 0) return m;
  m.e_rms = std::sqrt(sum_e2 / static_cast<double>(m.samples));
  m.u_rms = std::sqrt(sum_u2 / static_cast<double>(m.samples));
  // eq. (50): A is "the stroke of the reference"; half its peak-to-peak range equals a sine's
  // amplitude, which is what the paper's open-loop column fits (PLANT.md §4).
  m.stroke = 0.5 * (xd_hi - xd_lo);
  // Undefined for a constant xd (a stroke below 1 fm is rounding noise, not a stroke).
  m.e_rl = m.stroke > 1e-9 ? 100.0 * m.e_max / m.stroke : NAN;
  return m;
}

}  // namespace pealab

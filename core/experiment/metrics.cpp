#include "experiment/metrics.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

Metrics compute_metrics(std::span<const double> t, std::span<const double> xd, std::span<const double> x,
                        std::span<const double> x_true, std::span<const double> u, double from, double to) {
  const std::size_t n = std::min({t.size(), xd.size(), x.size(), u.size()});
  MetricsAccumulator acc(from, to, n);
  const bool has_true = x_true.size() >= n;
  for (std::size_t i = 0; i < n; ++i) acc.add(t[i], xd[i], x[i], has_true ? x_true[i] : NAN, u[i]);
  return acc.result();
}

Metrics compute_metrics(std::span<const double> t, std::span<const double> xd, std::span<const double> x,
                        std::span<const double> u, double from, double to) {
  return compute_metrics(t, xd, x, {}, u, from, to);
}

Metrics MetricsAccumulator::result() const noexcept {
  Metrics m = m_;
  m.e_rms_transient = n_start_ ? std::sqrt(sum_start_ / static_cast<double>(n_start_)) : NAN;
  if (m.samples == 0) return m;
  const double ns = static_cast<double>(m.samples);
  m.e_rms = std::sqrt(sum_e2_ / ns);
  m.u_rms = std::sqrt(sum_u2_ / ns);
  // eq. (50): A is "the stroke of the reference"; half its peak-to-peak range equals a sine's
  // amplitude, which is what the paper's open-loop column fits (plant-and-paper.md §4).
  m.stroke = 0.5 * (xd_hi_ - xd_lo_);
  // Undefined for a constant xd (a stroke below 1 fm is rounding noise, not a stroke).
  const bool has_stroke = m.stroke > 1e-9;
  m.e_rl = has_stroke ? 100.0 * m.e_max / m.stroke : NAN;
  if (!true_nan_) {
    m.e_rms_true = std::sqrt(sum_t2_ / ns);
    m.e_max_true = e_max_true_;
    m.e_rl_true = has_stroke ? 100.0 * e_max_true_ / m.stroke : NAN;
  }
  // The last sample outside the window above the band: peaks_ is decreasing in |e|, so the
  // entries above it are a prefix and its last one is the latest such sample.
  const double band = kSettlingBand * m.e_max;
  const auto above = std::partition_point(peaks_.begin(), peaks_.end(), [&](const auto& p) { return p.second > band; });
  m.settling_time = above == peaks_.begin() ? 0.0 : std::prev(above)->first;
  return m;
}

}  // namespace pealab

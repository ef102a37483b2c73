#pragma once
#include <cstddef>
#include <span>

namespace pealab {

/// Tracking metrics over a window (paper eq. (50)) plus effort and chattering figures.
struct Metrics {
  double e_rl = 0.0;    ///< %, 100 max|e| / A, A = half the peak-to-peak range of xd in the window
  double e_rms = 0.0;   ///< um
  double e_max = 0.0;   ///< um
  double u_rms = 0.0;   ///< V, RMS of the applied input
  double du_max = 0.0;  ///< V, largest |u_k - u_{k-1}| in the window (chattering)
  double stroke = 0.0;  ///< um, the A used by e_rl
  std::size_t samples = 0;
};

/// Metrics of e = x - xd over samples with from <= t < to. All spans have the same length.
Metrics compute_metrics(std::span<const double> t, std::span<const double> xd,
                        std::span<const double> x, std::span<const double> u, double from,
                        double to) noexcept;

}  // namespace pealab

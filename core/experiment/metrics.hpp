#pragma once
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <span>
#include <utility>
#include <vector>

namespace pealab {

/// Tracking metrics over a window (paper eq. (50)) plus effort, chattering, true-error and
/// transient figures. e = x - xd with x the measured position (the paper's); the *_true
/// figures use the true position x_true instead (known in simulation: NaN on hardware).
struct Metrics {
  double e_rl = 0.0;    ///< %, 100 max|e| / A, A = half the peak-to-peak range of xd in the window
  double e_rms = 0.0;   ///< um
  double e_max = 0.0;   ///< um
  double u_rms = 0.0;   ///< V, RMS of the applied input
  double du_max = 0.0;  ///< V, largest |u_k - u_{k-1}| in the window (chattering)
  double stroke = 0.0;  ///< um, the A used by e_rl
  /// The same three over the same window with e_true = x_true - xd (sensor noise and ADC
  /// steps not in it): what the stage did rather than what the sensor said.
  double e_rms_true = NAN, e_max_true = NAN, e_rl_true = NAN;
  double e_max_run = 0.0;        ///< um, largest |e| over the whole run after the settle (t >= 0)
  /// um, RMS of e over the first kTransientWindow s after the settle (the start-up a steady
  /// window hides); NaN when the run has no sample there.
  double e_rms_transient = NAN;
  /// s, the time after which |e| stays within 2 x e_max of the window for the rest of the run:
  /// the last sample (t >= 0) with |e| above that band, 0 if there is none.
  double settling_time = NAN;
  std::size_t samples = 0;
};

/// Length of the start-up window of Metrics::e_rms_transient (s after t = 0).
inline constexpr double kTransientWindow = 0.2;
/// Metrics::settling_time's band: |e| within this multiple of the window's e_max.
inline constexpr double kSettlingBand = 2.0;

/// The metrics fed one sample at a time: the one definition of the figures, used on a recorded
/// trace (compute_metrics) and on line in the step loop of a metrics-only run, so both give the
/// same numbers bit for bit (same operations in the same order). add() is real-time safe: the
/// settling-time record is sized once (`capacity`: the samples of the run after t = 0).
class MetricsAccumulator {
 public:
  /// Samples with from <= t < to count for the window figures.
  explicit MetricsAccumulator(double from = 0.0, double to = INFINITY, std::size_t capacity = 0)
      : from_(from), to_(to) {
    peaks_.reserve(capacity);
  }

  /// One sample: time t (s), reference xd, measured x and true x_true (um), applied input u (V).
  void add(double t, double xd, double x, double x_true, double u) noexcept {
    const double e = x - xd, ae = std::abs(e);
    if (t >= 0.0) {
      m_.e_max_run = std::max(m_.e_max_run, ae);
      if (t < kTransientWindow) {
        sum_start_ += e * e;
        ++n_start_;
      }
    }
    if (t < from_ || t >= to_) {
      // Outside the window: the suffix maxima of |e| (time order, |e| decreasing), enough to
      // find the last sample above any band once the window's e_max is known.
      if (t >= 0.0) {
        while (!peaks_.empty() && peaks_.back().second <= ae) peaks_.pop_back();
        if (peaks_.size() < peaks_.capacity()) peaks_.emplace_back(t, ae);
      }
      return;
    }
    sum_e2_ += e * e;
    m_.e_max = std::max(m_.e_max, ae);
    const double et = x_true - xd;
    sum_t2_ += et * et;
    e_max_true_ = std::max(e_max_true_, std::abs(et));
    if (et != et) true_nan_ = true;  // no true position (hardware): no true figures
    sum_u2_ += u * u;
    if (m_.samples > 0) m_.du_max = std::max(m_.du_max, std::abs(u - u_prev_));
    u_prev_ = u;
    xd_lo_ = std::min(xd_lo_, xd);
    xd_hi_ = std::max(xd_hi_, xd);
    ++m_.samples;
  }
  /// Without a true position (hardware, or a caller that has none): the *_true figures are NaN.
  void add(double t, double xd, double x, double u) noexcept { add(t, xd, x, NAN, u); }
  /// The figures of the samples so far.
  Metrics result() const noexcept;

 private:
  double from_, to_;
  Metrics m_;
  double sum_e2_ = 0.0, sum_u2_ = 0.0, u_prev_ = 0.0, sum_t2_ = 0.0, e_max_true_ = 0.0;
  bool true_nan_ = false;
  double sum_start_ = 0.0;
  std::size_t n_start_ = 0;
  double xd_lo_ = INFINITY, xd_hi_ = -INFINITY;
  std::vector<std::pair<double, double>> peaks_;  // (t, |e|), suffix maxima outside the window
};

/// Metrics of e = x - xd over samples with from <= t < to. All spans have the same length;
/// `x_true` may be empty (then the *_true figures are NaN).
Metrics compute_metrics(std::span<const double> t, std::span<const double> xd, std::span<const double> x,
                        std::span<const double> x_true, std::span<const double> u, double from, double to);
/// Without a true position.
Metrics compute_metrics(std::span<const double> t, std::span<const double> xd,
                        std::span<const double> x, std::span<const double> u, double from,
                        double to);

}  // namespace pealab

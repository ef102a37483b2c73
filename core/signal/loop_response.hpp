#pragma once
// The loop measured from data: a probe p (signal/excitation) enters at the plant input or
// output, and the recorded p, applied input u and measured output y give the loop's
// sensitivities without any model (MATLAB's loopsens / frestimate with an injection point):
//
//   probe at u (u = u_c + p, u the voltage the stage gets):  S = U/P,  T = 1 - S,  PS = Y/P
//   probe at y (the controller sees y + p):                  S = 1 + Y/P,  T = -Y/P,  KS = -U/P
//
// with L = T/S the loop gain (any delay of the loop is in it). From L and S, the margins of
// `allmargin`: the gain margin at the phase crossover (arg L = -180 deg) with the smallest gain
// margin, the phase margin at the gain crossover (|L| = 1) with the smallest phase margin, the
// peak sensitivity Ms = max |S| and Mt = max |T| over the valid bins (the grid's maxima: a peak
// between two tones is not seen, so Ms is a lower bound on the continuous one), with crossings
// interpolated linearly in log f between adjacent valid bins.
#include <optional>
#include <span>
#include <string>

#include "signal/excitation.hpp"
#include "signal/frf.hpp"

namespace pealab {

/// Margins of a measured loop (NaN where there is no such crossing among the valid bins).
struct LoopMargins {
  double gm_db = NAN;        ///< gain margin (dB) at the phase crossover with the smallest one
  double pm_deg = NAN;       ///< phase margin (deg) at the gain crossover with the smallest one
  double ms_db = NAN;        ///< peak sensitivity 20 log10 max |S|
  double mt_db = NAN;        ///< peak complementary sensitivity 20 log10 max |T|
  double f_crossover = NAN;  ///< Hz, the gain crossover of pm_deg
  double f_ms = NAN;         ///< Hz, where |S| peaks
  double f_gm = NAN;         ///< Hz, the phase crossover of gm_db
};

/// S, T and the third sensitivity (PS for a probe at u, KS for one at y) on the probe's bins,
/// with the margins. Each carries the bins' coherence, averages, input PSD and validity of the
/// measured pair it comes from (S and T share them).
struct LoopResponse {
  ExcitationConfig::At at = ExcitationConfig::At::kU;
  FrequencyResponse s, t, third;
  std::string third_name;  ///< "PS" (probe at u) or "KS" (probe at y)
  LoopMargins margins;
};

/// The loop from the probe p, the applied input u and the measured output y (the sensor, without
/// the probe), sampled at fs. `period` > 0: a periodic probe analysed over whole periods
/// (estimate_periodic); 0: Welch with `segment` (0 = automatic). Throws std::invalid_argument
/// as the estimators do.
LoopResponse measure_loop(ExcitationConfig::At at, std::span<const double> p, std::span<const double> u,
                          std::span<const double> y, double fs, std::size_t period, std::size_t segment = 0,
                          double f_max = 1e300);

/// The margins of a loop from its sensitivity S and complementary sensitivity T on the same bins
/// (only bins valid in both count).
LoopMargins loop_margins(const FrequencyResponse& s, const FrequencyResponse& t);

}  // namespace pealab

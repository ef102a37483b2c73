#include "experiment/run_diagnostics.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

namespace {
// Half a code of a converter over [lo, hi]: a value this close to an end is at that end.
double half_lsb(double lo, double hi, double bits) {
  return 0.5 * (hi - lo) / (std::ldexp(1.0, static_cast<int>(bits)) - 1.0);
}
}  // namespace

RunDiagnostics diagnose_run(std::span<const double> t, std::span<const double> u, std::span<const double> x,
                            const PeaStage::Params& plant, double from, double to, const DiagnosticLimits& limits) {
  RunDiagnostics d;
  const double u_lo = plant[PeaStage::kUMin], u_hi = plant[PeaStage::kUMax];
  const double x_lo = plant[PeaStage::kXMin], x_hi = plant[PeaStage::kXMax];
  const double u_tol = half_lsb(u_lo, u_hi, plant[PeaStage::kDacBits]);
  const double x_tol = half_lsb(x_lo, x_hi, plant[PeaStage::kAdcBits]);
  d.chatter_threshold = limits.chatter_step * (u_hi - u_lo);
  const std::size_t n = std::min({t.size(), u.size(), x.size()});
  std::size_t rail = 0, adc = 0, chatter = 0, steps = 0;
  bool have_prev = false;
  double u_prev = 0.0;
  for (std::size_t i = 0; i < n; ++i) {
    if (t[i] < from || t[i] >= to) continue;
    ++d.samples;
    if (u[i] <= u_lo + u_tol || u[i] >= u_hi - u_tol) ++rail;
    if (x[i] <= x_lo + x_tol || x[i] >= x_hi - x_tol) ++adc;
    if (have_prev) {
      const double du = std::abs(u[i] - u_prev);
      d.du_max = std::max(d.du_max, du);
      ++steps;
      if (du > d.chatter_threshold) ++chatter;
    }
    u_prev = u[i];
    have_prev = true;
  }
  if (d.samples == 0) return d;
  const double ns = static_cast<double>(d.samples);
  d.dac_rail_fraction = static_cast<double>(rail) / ns;
  d.adc_range_fraction = static_cast<double>(adc) / ns;
  d.chatter_fraction = steps ? static_cast<double>(chatter) / static_cast<double>(steps) : 0.0;
  if (d.dac_rail_fraction > limits.rail_warn) d.warnings.emplace_back("saturated");
  if (d.chatter_fraction > limits.chatter_warn) d.warnings.emplace_back("chattering");
  if (d.adc_range_fraction > limits.adc_warn) d.warnings.emplace_back("adc_range");
  return d;
}

}  // namespace pealab

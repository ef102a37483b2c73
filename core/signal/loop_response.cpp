#include "signal/loop_response.hpp"

#include <cmath>
#include <numbers>
#include <vector>

namespace pealab {

namespace {
constexpr double kDeg = 180.0 / std::numbers::pi;

// Into (-180, 180].
double wrap180(double deg) {
  double d = std::fmod(deg + 180.0, 360.0);
  if (d <= 0.0) d += 360.0;
  return d - 180.0;
}

FrequencyResponse mapped(const FrequencyResponse& from, std::complex<double> a, std::complex<double> b) {
  FrequencyResponse r = from;  // bins, coherence, averages, input PSD: those of the measured pair
  for (auto& h : r.h) h = a + b * h;
  finish_response(r);
  return r;
}
}  // namespace

LoopResponse measure_loop(ExcitationConfig::At at, std::span<const double> p, std::span<const double> u,
                          std::span<const double> y, double fs, std::size_t period, std::size_t segment, double f_max) {
  auto est = [&](std::span<const double> out) {
    return period > 0 ? estimate_periodic(p, out, fs, period, f_max) : estimate_frf(p, out, fs, segment, f_max);
  };
  const FrequencyResponse pu = est(u), py = est(y);
  LoopResponse r;
  r.at = at;
  if (at == ExcitationConfig::At::kY) {  // y_c = y + p: S = Y_c/P, T = -Y/P, KS = -U/P
    r.s = mapped(py, 1.0, 1.0);
    r.t = mapped(py, 0.0, -1.0);
    r.third = mapped(pu, 0.0, -1.0);
    r.third_name = "KS";
  } else {  // u = u_c + p: S = U/P, T = 1 - S (u_c = -T p), PS = Y/P
    r.s = pu;
    r.t = mapped(pu, 1.0, -1.0);
    r.third = py;
    r.third_name = "PS";
  }
  r.margins = loop_margins(r.s, r.t);
  return r;
}

LoopMargins loop_margins(const FrequencyResponse& s, const FrequencyResponse& t) {
  LoopMargins m;
  struct Bin {
    double f, g_db, ph_deg;
  };
  std::vector<Bin> bins;  // the loop gain L = T/S on the bins valid in both
  double ms = -INFINITY, mt = -INFINITY;
  for (std::size_t i = 0; i < s.h.size() && i < t.h.size(); ++i) {
    if (!s.valid[i] || !t.valid[i] || s.f[i] != t.f[i]) continue;
    const auto L = t.h[i] / s.h[i];
    if (!std::isfinite(std::abs(L)) || std::abs(L) == 0.0) continue;
    bins.push_back({s.f[i], 20.0 * std::log10(std::abs(L)), std::arg(L) * kDeg});
    if (s.mag_db[i] > ms) {
      ms = s.mag_db[i];
      m.f_ms = s.f[i];
    }
    mt = std::max(mt, t.mag_db[i]);
  }
  if (bins.empty()) return m;
  m.ms_db = ms;
  m.mt_db = mt;
  for (std::size_t i = 0; i + 1 < bins.size(); ++i) {
    const Bin& a = bins[i];
    const Bin& b = bins[i + 1];
    const double la = std::log(a.f), lb = std::log(b.f);
    const double dph = wrap180(b.ph_deg - a.ph_deg);  // the bins are close: the short way round
    // Gain crossover |L| = 1: the phase margin there is 180 + arg L.
    if ((a.g_db >= 0.0) != (b.g_db >= 0.0)) {
      const double frac = a.g_db / (a.g_db - b.g_db);
      const double pm = wrap180(a.ph_deg + frac * dph + 180.0);
      if (std::isnan(m.pm_deg) || std::abs(pm) < std::abs(m.pm_deg)) {
        m.pm_deg = pm;
        m.f_crossover = std::exp(la + frac * (lb - la));
      }
    }
    // Phase crossover arg L = -180 (= 180): the gain margin there is -20 log10 |L|.
    const double end = a.ph_deg + dph;
    if (dph != 0.0 && (end > 180.0 || end <= -180.0)) {
      const double frac = ((end > 180.0 ? 180.0 : -180.0) - a.ph_deg) / dph;
      const double gm = -(a.g_db + frac * (b.g_db - a.g_db));
      if (std::isnan(m.gm_db) || std::abs(gm) < std::abs(m.gm_db)) {
        m.gm_db = gm;
        m.f_gm = std::exp(la + frac * (lb - la));
      }
    }
  }
  return m;
}

}  // namespace pealab

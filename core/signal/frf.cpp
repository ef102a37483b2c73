#include "signal/frf.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <unsupported/Eigen/FFT>

namespace pealab {

namespace {
using cd = std::complex<double>;

// Cross and auto spectra accumulated over segments (or periods), per bin k = 1 .. bins-1.
struct Spectra {
  std::vector<double> sxx, syy, max_seg;
  std::vector<cd> sxy;
  std::vector<std::vector<double>> seg_power;  // |X_s(k)|^2 per segment, to count the averages
  explicit Spectra(std::size_t bins) : sxx(bins, 0.0), syy(bins, 0.0), max_seg(bins, 0.0), sxy(bins, 0.0) {}
  void add(const std::vector<cd>& fx, const std::vector<cd>& fy) {
    std::vector<double> p(sxx.size(), 0.0);
    for (std::size_t k = 1; k < sxx.size(); ++k) {
      p[k] = std::norm(fx[k]);
      sxx[k] += p[k];
      syy[k] += std::norm(fy[k]);
      sxy[k] += std::conj(fx[k]) * fy[k];
      max_seg[k] = std::max(max_seg[k], p[k]);
    }
    seg_power.push_back(std::move(p));
  }
  int averages(std::size_t k) const {
    int n = 0;
    for (const auto& p : seg_power) n += p[k] >= kSegmentShare * max_seg[k] && max_seg[k] > 0.0;
    return n;
  }
};

// The response from accumulated spectra; `psd_scale` turns sum |X|^2 into a one-sided PSD.
FrequencyResponse response(const Spectra& s, double fs, std::size_t n, double f_max, double psd_scale,
                           const char* method) {
  FrequencyResponse r;
  r.method = method;
  r.segment = n;
  for (std::size_t k = 1; k < s.sxx.size(); ++k) {
    const double f = fs * static_cast<double>(k) / static_cast<double>(n);
    if (f > f_max) break;
    if (!(s.sxx[k] > 0.0)) continue;  // no input power at all at this bin: no estimate
    r.f.push_back(f);
    r.h.push_back(s.sxy[k] / s.sxx[k]);
    r.coherence.push_back(s.syy[k] > 0.0 ? std::min(1.0, std::norm(s.sxy[k]) / (s.sxx[k] * s.syy[k])) : 0.0);
    r.input_psd.push_back(psd_scale * s.sxx[k]);
    r.averages.push_back(s.averages(k));
  }
  finish_response(r);
  return r;
}
}  // namespace

void fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  if (n == 0 || (n & (n - 1)) != 0) throw std::invalid_argument("fft: size must be a power of two");
  Eigen::FFT<double> f;
  std::vector<cd> out;
  f.fwd(out, a);
  a = std::move(out);
}

void finish_response(FrequencyResponse& r) {
  const std::size_t n = r.h.size();
  r.mag_db.resize(n);
  r.phase_deg.resize(n);
  r.valid.assign(n, false);
  double peak = 0.0;
  for (double p : r.input_psd) peak = std::max(peak, p);
  for (std::size_t i = 0; i < n; ++i) {
    r.mag_db[i] = 20.0 * std::log10(std::abs(r.h[i]));
    r.phase_deg[i] = std::arg(r.h[i]) * 180.0 / std::numbers::pi;
    r.valid[i] = i < r.input_psd.size() && i < r.averages.size() && r.input_psd[i] >= kMinInputShare * peak &&
                 r.averages[i] >= kMinAverages && std::isfinite(r.mag_db[i]);
  }
}

namespace {
std::size_t default_segment(std::size_t samples) {
  std::size_t segment = 64;
  while (segment * 2 <= samples / 4) segment *= 2;
  return segment;
}
}  // namespace

std::size_t sweep_segment(double fs, double rate, std::size_t samples) {
  std::size_t segment = default_segment(samples);
  if (!(rate > 0.0) || !std::isfinite(rate) || !(fs > 0.0)) return segment;
  const auto sweeps_at_most_a_bin_per_segment = [&](std::size_t n) {
    const double t = static_cast<double>(n) / fs;
    return t * t * rate <= 1.0;
  };
  while (segment > 64 && !sweeps_at_most_a_bin_per_segment(segment)) segment /= 2;
  return segment;
}

FrequencyResponse estimate_frf(std::span<const double> x, std::span<const double> y, double fs, std::size_t segment,
                               double f_max) {
  if (x.size() != y.size()) throw std::invalid_argument("estimate_frf: input and output lengths differ");
  if (!(fs > 0.0)) throw std::invalid_argument("estimate_frf: fs must be positive");
  if (segment == 0) segment = default_segment(x.size());
  if ((segment & (segment - 1)) != 0 || segment < 8) throw std::invalid_argument("estimate_frf: segment must be a power of two >= 8");
  if (x.size() < segment) throw std::invalid_argument("estimate_frf: fewer samples than one segment");
  const std::size_t half = segment / 2;  // bins 1 .. half-1 (Nyquist left out)
  std::vector<double> w(segment);
  double w2 = 0.0;
  for (std::size_t n = 0; n < segment; ++n) {
    w[n] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(n) / static_cast<double>(segment));
    w2 += w[n] * w[n];
  }
  Spectra s(half);
  Eigen::FFT<double> tr;
  std::vector<double> bx(segment), by(segment);
  std::vector<cd> fx, fy;
  std::size_t used = 0;
  for (std::size_t start = 0; start + segment <= x.size(); start += half) {
    double mx = 0.0, my = 0.0;  // each segment's mean removed: offsets leak into the low bins
    for (std::size_t n = 0; n < segment; ++n) {
      mx += x[start + n];
      my += y[start + n];
    }
    mx /= static_cast<double>(segment);
    my /= static_cast<double>(segment);
    for (std::size_t n = 0; n < segment; ++n) {
      bx[n] = (x[start + n] - mx) * w[n];
      by[n] = (y[start + n] - my) * w[n];
    }
    tr.fwd(fx, bx);
    tr.fwd(fy, by);
    s.add(fx, fy);
    used = start + segment;
  }
  const double scale = 2.0 / (static_cast<double>(s.seg_power.size()) * fs * w2);  // scipy's 'density'
  auto r = response(s, fs, segment, f_max, scale, "welch");
  r.used = used;
  return r;
}

FrequencyResponse estimate_periodic(std::span<const double> x, std::span<const double> y, double fs, std::size_t period,
                                    double f_max) {
  if (x.size() != y.size()) throw std::invalid_argument("estimate_periodic: input and output lengths differ");
  if (!(fs > 0.0)) throw std::invalid_argument("estimate_periodic: fs must be positive");
  if (period < 2) throw std::invalid_argument("estimate_periodic: a period needs at least 2 samples");
  const std::size_t blocks = x.size() / period;
  if (blocks == 0) throw std::invalid_argument("estimate_periodic: fewer samples than one period");
  Spectra s((period + 1) / 2);  // bins 1 .. ceil(period/2)-1: below Nyquist
  Eigen::FFT<double> tr;
  std::vector<double> bx(period), by(period);
  std::vector<cd> fx, fy;
  for (std::size_t b = 0; b < blocks; ++b) {
    std::copy_n(x.begin() + static_cast<std::ptrdiff_t>(b * period), period, bx.begin());
    std::copy_n(y.begin() + static_cast<std::ptrdiff_t>(b * period), period, by.begin());
    tr.fwd(fx, bx);  // no window, no mean removal: DC is not reported and every tone is on its bin
    tr.fwd(fy, by);
    s.add(fx, fy);
  }
  const double scale = 2.0 / (static_cast<double>(blocks) * fs * static_cast<double>(period));
  auto r = response(s, fs, period, f_max, scale, "periodic");
  r.used = blocks * period;
  return r;
}

}  // namespace pealab

#include "signal/frf.hpp"

#include <cmath>
#include <numbers>
#include <stdexcept>

namespace pealab {

void fft(std::vector<std::complex<double>>& a) {
  const std::size_t n = a.size();
  if (n == 0 || (n & (n - 1)) != 0) throw std::invalid_argument("fft: size must be a power of two");
  for (std::size_t i = 1, j = 0; i < n; ++i) {  // bit-reversal permutation
    std::size_t bit = n >> 1;
    for (; j & bit; bit >>= 1) j ^= bit;
    j ^= bit;
    if (i < j) std::swap(a[i], a[j]);
  }
  for (std::size_t len = 2; len <= n; len <<= 1) {  // Cooley-Tukey butterflies
    const double ang = -2.0 * std::numbers::pi / static_cast<double>(len);
    for (std::size_t i = 0; i < n; i += len)
      for (std::size_t k = 0; k < len / 2; ++k) {
        // Twiddles from the angle directly (not by repeated multiplication): no drift for big N.
        const std::complex<double> w(std::cos(ang * static_cast<double>(k)), std::sin(ang * static_cast<double>(k)));
        const auto u = a[i + k], v = a[i + k + len / 2] * w;
        a[i + k] = u + v;
        a[i + k + len / 2] = u - v;
      }
  }
}

FrequencyResponse estimate_frf(std::span<const double> x, std::span<const double> y, double fs, std::size_t segment,
                               double f_max) {
  if (x.size() != y.size()) throw std::invalid_argument("estimate_frf: input and output lengths differ");
  if (!(fs > 0.0)) throw std::invalid_argument("estimate_frf: fs must be positive");
  if (segment == 0) {
    segment = 64;
    while (segment * 2 <= x.size() / 4) segment *= 2;
  }
  if ((segment & (segment - 1)) != 0 || segment < 8) throw std::invalid_argument("estimate_frf: segment must be a power of two >= 8");
  if (x.size() < segment) throw std::invalid_argument("estimate_frf: fewer samples than one segment");
  const std::size_t half = segment / 2, bins = half;  // bins 1 .. half-1 (Nyquist left out)
  std::vector<double> w(segment);
  for (std::size_t n = 0; n < segment; ++n)
    w[n] = 0.5 - 0.5 * std::cos(2.0 * std::numbers::pi * static_cast<double>(n) / static_cast<double>(segment));
  std::vector<double> sxx(bins, 0.0), syy(bins, 0.0);
  std::vector<std::complex<double>> sxy(bins, 0.0), fx(segment), fy(segment);
  for (std::size_t start = 0; start + segment <= x.size(); start += half) {
    double mx = 0.0, my = 0.0;  // each segment's mean removed: offsets leak into the low bins
    for (std::size_t n = 0; n < segment; ++n) {
      mx += x[start + n];
      my += y[start + n];
    }
    mx /= static_cast<double>(segment);
    my /= static_cast<double>(segment);
    for (std::size_t n = 0; n < segment; ++n) {
      fx[n] = (x[start + n] - mx) * w[n];
      fy[n] = (y[start + n] - my) * w[n];
    }
    fft(fx);
    fft(fy);
    for (std::size_t k = 1; k < bins; ++k) {
      sxx[k] += std::norm(fx[k]);
      syy[k] += std::norm(fy[k]);
      sxy[k] += std::conj(fx[k]) * fy[k];
    }
  }
  FrequencyResponse r;
  for (std::size_t k = 1; k < bins; ++k) {
    const double f = fs * static_cast<double>(k) / static_cast<double>(segment);
    if (f > f_max) break;
    if (!(sxx[k] > 0.0)) continue;  // no input power at this bin: no estimate
    const std::complex<double> h = sxy[k] / sxx[k];
    r.f.push_back(f);
    r.mag_db.push_back(20.0 * std::log10(std::abs(h)));
    r.phase_deg.push_back(std::arg(h) * 180.0 / std::numbers::pi);
    r.coherence.push_back(syy[k] > 0.0 ? std::min(1.0, std::norm(sxy[k]) / (sxx[k] * syy[k])) : 0.0);
  }
  return r;
}

}  // namespace pealab

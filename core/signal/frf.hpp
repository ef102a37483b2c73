#pragma once
// Frequency response estimates from one record of input x and output y (a chirp or multisine
// run): Welch's averaged periodograms with a Hann window and 50 % overlap, the H1 estimator
// H = S_xy / S_xx (unbiased by output noise) and the magnitude-squared coherence
// C = |S_xy|^2 / (S_xx S_yy), which says where H can be trusted (near 1: y is linear in x there).
// Pure: a small radix-2 FFT of our own, no I/O.
#include <complex>
#include <cstddef>
#include <span>
#include <vector>

namespace pealab {

/// In-place radix-2 FFT (a.size() must be a power of two), X_k = sum_n a_n e^{-2 pi i k n / N}.
void fft(std::vector<std::complex<double>>& a);

struct FrequencyResponse {
  std::vector<double> f;          ///< Hz, bins 1 .. up to f_max
  std::vector<double> mag_db;     ///< 20 log10 |H|
  std::vector<double> phase_deg;  ///< arg H in (-180, 180]
  std::vector<double> coherence;  ///< 0..1
};

/// H1 estimate of y/x sampled at fs (Hz). `segment` is the Welch segment length (a power of two,
/// at most x.size()); 0 picks the largest power of two <= size/4 (at least 64). Bins above
/// f_max (and DC) are left out. Throws std::invalid_argument for mismatched or too short input.
FrequencyResponse estimate_frf(std::span<const double> x, std::span<const double> y, double fs,
                               std::size_t segment = 0, double f_max = 1e300);

}  // namespace pealab

#pragma once
// Frequency response estimates from one record of input x and output y, with what each bin
// knows: its number of averages and the input's power there, and whether it can be trusted.
//
//   - Welch (any excitation: chirp, noise, a multisine not declared periodic): averaged
//     periodograms with a Hann window and 50 % overlap; H1 = S_xy / S_xx (unbiased by output
//     noise); coherence C = |S_xy|^2 / (S_xx S_yy).
//   - Periodic (a multisine whose reference declares its period, signal/reference.hpp): the
//     record is cut into whole periods and each is transformed without a window, so a tone sits
//     exactly on its bin (no leakage, no window bias); H1 and C over the periods.
//
// A bin is `valid` only when the input excites it (input PSD at least kMinInputShare of the
// band's peak) and when at least kMinAverages segments or periods carry that excitation: with
// one average the coherence is 1 whatever the data, so it says nothing. A chirp puts each
// frequency into one or two Welch segments only: those bins count as that many averages.
// Pure: no I/O; the transforms are Eigen's FFT (kissfft, any length).
#include <complex>
#include <cstddef>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

namespace pealab {

/// In-place FFT of a power-of-two length, X_k = sum_n a_n e^{-2 pi i k n / N} (Eigen's FFT).
/// Throws std::invalid_argument for a length that is not a power of two.
void fft(std::vector<std::complex<double>>& a);

/// A bin needs at least this many averages (Welch segments or periods) carrying excitation.
inline constexpr int kMinAverages = 4;
/// A bin needs an input PSD of at least this share of the largest in the band.
inline constexpr double kMinInputShare = 1e-3;
/// A Welch segment counts as an average at a bin when its input power there is at least this
/// share of the largest segment's at that bin (a chirp's other segments carry ~nothing).
inline constexpr double kSegmentShare = 1e-3;

struct FrequencyResponse {
  std::string method;                   ///< "welch" or "periodic"
  std::vector<double> f;                ///< Hz, bins 1 .. up to f_max
  std::vector<std::complex<double>> h;  ///< the estimate H1
  std::vector<double> mag_db;           ///< 20 log10 |H|
  std::vector<double> phase_deg;        ///< arg H in (-180, 180]
  std::vector<double> coherence;        ///< 0..1 (1 with a single average: meaningless, not valid)
  std::vector<double> input_psd;        ///< one-sided PSD of the input (input unit^2/Hz)
  std::vector<int> averages;            ///< segments or periods that carry excitation at the bin
  std::vector<bool> valid;              ///< excited and averaged enough (see above)
  std::size_t segment = 0;              ///< samples per Welch segment or per period
  std::size_t used = 0;                 ///< samples of the record analysed
};

/// H1 estimate of y/x sampled at fs (Hz), Welch's method. `segment` is the segment length (a
/// power of two, at most x.size()); 0 picks the largest power of two <= size/4 (at least 64).
/// Bins above f_max (and DC) are left out, and bins where the input has no power at all.
/// Throws std::invalid_argument for mismatched or too short input.
FrequencyResponse estimate_frf(std::span<const double> x, std::span<const double> y, double fs,
                               std::size_t segment = 0, double f_max = 1e300);

/// The automatic Welch segment for a linear sweep of `rate` Hz/s over a record of `samples` at fs:
/// the largest power of two N (64 <= N <= the default, samples/4) with (N/fs)^2 rate <= 1, so
/// the sweep takes at least one segment length to cross one bin width fs/N. A segment of the
/// default length (a quarter of the record) sees the whole sweep in about four segments, so every
/// bin gets one or two averages and none is valid; at this length the sweep lingers in each bin's
/// Hann main lobe (4 bins) for 4 segment lengths, 8 half-overlapped segments: at least
/// kMinAverages carry it. Fewer bins, each one averaged. rate <= 0 (or not finite): the default.
std::size_t sweep_segment(double fs, double rate, std::size_t samples);

/// H1 estimate over whole periods of `period` samples (any length), no window: every bin of the
/// period's grid f_k = k fs / period (k >= 1) up to f_max. The record is cut into
/// floor(size / period) blocks from its first sample (the rest is dropped). Throws
/// std::invalid_argument for mismatched input, a period below 2 or a record shorter than one.
FrequencyResponse estimate_periodic(std::span<const double> x, std::span<const double> y, double fs,
                                    std::size_t period, double f_max = 1e300);

/// Recomputes mag_db, phase_deg from h and valid from input_psd and averages (after h changed).
void finish_response(FrequencyResponse& r);

}  // namespace pealab

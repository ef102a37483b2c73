#pragma once
// LatencyHistogram: the one histogram of durations (wake-up latency, execution time, round trip,
// pacing lateness) that the real-time loop fills and anyone reads, live or at the end.
//
// Bins: 0.1 us below 1 ms, 10 us from 1 ms to 100 ms, one last bin for the rest; the exact
// maximum is kept beside them. Allocated once, in the constructor. add() is for one writer (the
// loop's thread) and uses relaxed atomic stores, so another thread (a supervisor publishing live
// figures) may read percentiles() at any time without a lock and without tearing a count.
//
// Percentile rule: the q-quantile is the upper edge of the first bin at which at least
// ceil(q n) samples lie at or below, capped at the maximum (conservative by at most one bin).
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace pealab::realtime {

/// p50 / p99 / max of one measured quantity (microseconds); zeros when no samples.
struct Percentiles {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
};

class LatencyHistogram {
 public:
  static constexpr std::int64_t kFineNs = 100;                // 0.1 us bins ...
  static constexpr std::int64_t kFineLimitNs = 1'000'000;     // ... below 1 ms
  static constexpr std::int64_t kCoarseNs = 10'000;           // 10 us bins ...
  static constexpr std::int64_t kCoarseLimitNs = 100'000'000; // ... below 100 ms
  static constexpr std::size_t kFineBins = kFineLimitNs / kFineNs;
  static constexpr std::size_t kCoarseBins = (kCoarseLimitNs - kFineLimitNs) / kCoarseNs;
  static constexpr std::size_t kBins = kFineBins + kCoarseBins + 1;  // + the overflow bin

  LatencyHistogram();

  /// Setup (no concurrent add): empties every bin.
  void reset() noexcept;
  /// Real-time, one writer: one sample of `ns` nanoseconds (negative counts as 0).
  void add(std::int64_t ns) noexcept;

  /// Any thread: samples so far, and the p50/p99/max in microseconds.
  std::int64_t count() const noexcept { return count_.load(std::memory_order_relaxed); }
  Percentiles percentiles() const noexcept;
  /// Any thread: the q-quantile in microseconds (0 < q <= 1).
  double quantile_us(double q) const noexcept;
  /// Any thread: counts regrouped into `bins` bins of `bin_us` microseconds from 0, the last one
  /// collecting the rest, trailing empty bins cut (what the stored and live `histogram` show).
  std::vector<std::int64_t> coarse(double bin_us, std::size_t bins) const;

 private:
  std::unique_ptr<std::atomic<std::int64_t>[]> bins_;
  std::atomic<std::int64_t> count_{0}, max_ns_{0};
};

}  // namespace pealab::realtime

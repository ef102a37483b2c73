#include "realtime/latency_histogram.hpp"

#include <algorithm>
#include <cmath>

namespace pealab::realtime {

namespace {

std::size_t bin_of(std::int64_t ns) noexcept {
  using H = LatencyHistogram;
  if (ns < H::kFineLimitNs) return static_cast<std::size_t>(ns / H::kFineNs);
  if (ns < H::kCoarseLimitNs) return H::kFineBins + static_cast<std::size_t>((ns - H::kFineLimitNs) / H::kCoarseNs);
  return H::kBins - 1;
}

// Upper edge (ns) of a bin: a percentile is reported conservatively.
std::int64_t upper_edge(std::size_t bin) noexcept {
  using H = LatencyHistogram;
  if (bin < H::kFineBins) return static_cast<std::int64_t>(bin + 1) * H::kFineNs;
  if (bin < H::kBins - 1) return H::kFineLimitNs + static_cast<std::int64_t>(bin - H::kFineBins + 1) * H::kCoarseNs;
  return H::kCoarseLimitNs;
}

// Lower edge (ns) of a bin, to regroup it.
std::int64_t lower_edge(std::size_t bin) noexcept { return bin == 0 ? 0 : upper_edge(bin - 1); }

}  // namespace

LatencyHistogram::LatencyHistogram() : bins_(new std::atomic<std::int64_t>[kBins]) { reset(); }

void LatencyHistogram::reset() noexcept {
  for (std::size_t b = 0; b < kBins; ++b) bins_[b].store(0, std::memory_order_relaxed);
  count_.store(0, std::memory_order_relaxed);
  max_ns_.store(0, std::memory_order_relaxed);
}

void LatencyHistogram::add(std::int64_t ns) noexcept {
  if (ns < 0) ns = 0;
  auto& b = bins_[bin_of(ns)];
  // One writer: load + store, not a read-modify-write (no lock prefix in the loop).
  b.store(b.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (ns > max_ns_.load(std::memory_order_relaxed)) max_ns_.store(ns, std::memory_order_relaxed);
  count_.store(count_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
}

double LatencyHistogram::quantile_us(double q) const noexcept {
  // Bins are read after the count: a reader racing the writer may see one sample more in the
  // bins than in the count, never fewer (so the walk always ends inside the bins).
  const std::int64_t n = count();
  const std::int64_t max_ns = max_ns_.load(std::memory_order_relaxed);
  if (n == 0) return 0.0;
  const auto rank = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(q * static_cast<double>(n))));
  std::int64_t seen = 0;
  for (std::size_t b = 0; b < kBins; ++b) {
    seen += bins_[b].load(std::memory_order_relaxed);
    if (seen >= rank) return static_cast<double>(std::min(upper_edge(b), max_ns)) / 1e3;
  }
  return static_cast<double>(max_ns) / 1e3;
}

Percentiles LatencyHistogram::percentiles() const noexcept {
  Percentiles out;
  if (count() == 0) return out;
  out.p50 = quantile_us(0.50);
  out.p99 = quantile_us(0.99);
  out.max = static_cast<double>(max_ns_.load(std::memory_order_relaxed)) / 1e3;
  return out;
}

std::vector<std::int64_t> LatencyHistogram::coarse(double bin_us, std::size_t bins) const {
  std::vector<std::int64_t> out(std::max<std::size_t>(bins, 1), 0);
  const double bin_ns = bin_us * 1e3;
  for (std::size_t b = 0; b < kBins; ++b) {
    const std::int64_t c = bins_[b].load(std::memory_order_relaxed);
    if (c == 0) continue;
    const auto at = static_cast<std::size_t>(static_cast<double>(lower_edge(b)) / bin_ns);
    out[std::min(at, out.size() - 1)] += c;
  }
  std::size_t last = 0;
  for (std::size_t i = 0; i < out.size(); ++i)
    if (out[i]) last = i + 1;
  out.resize(last);
  return out;
}

}  // namespace pealab::realtime

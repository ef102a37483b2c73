// LatencyHistogram: the one histogram the real-time loop fills and everyone reads. Percentiles
// are the upper edge of the bin holding the rank ceil(q n), capped at the exact maximum; the
// regrouping for the stored/live `histogram` puts each fine bin in the coarse bin of its lower
// edge, the last coarse bin collecting the rest; a reader racing the writer sees whole counts.
#include "realtime/latency_histogram.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <thread>

namespace {

using pealab::realtime::LatencyHistogram;

TEST(LatencyHistogram, PercentilesAreTheUpperBinEdgeCappedAtTheMaximum) {
  LatencyHistogram h;
  EXPECT_EQ(h.percentiles().p99, 0.0);
  for (int i = 1; i <= 100; ++i) h.add(i * 1000);  // 1 .. 100 us
  const auto p = h.percentiles();
  EXPECT_DOUBLE_EQ(p.p50, 50.1);   // rank 50: 50 us, in the 0.1 us bin [50.0, 50.1)
  EXPECT_DOUBLE_EQ(p.p99, 99.1);
  EXPECT_DOUBLE_EQ(p.max, 100.0);  // capped: not 100.1
  h.add(5'000'000);                // 5 ms: a 10 us bin
  EXPECT_DOUBLE_EQ(h.percentiles().max, 5000.0);
  h.add(-7);                       // negative counts as 0
  EXPECT_EQ(h.count(), 102);
  h.reset();
  EXPECT_EQ(h.count(), 0);
}

TEST(LatencyHistogram, CoarseBinsRegroupAndTheLastCollectsTheRest) {
  LatencyHistogram h;
  h.add(1'000);        // 1 us -> bin 0 of 5 us
  h.add(7'000);        // 7 us -> bin 1
  h.add(999'000);      // 999 us -> bin 199
  h.add(50'000'000);   // 50 ms -> the last bin
  h.add(500'000'000);  // beyond 100 ms -> the last bin
  const auto c = h.coarse(5.0, 200);
  ASSERT_EQ(c.size(), 200u);
  EXPECT_EQ(c[0], 1);
  EXPECT_EQ(c[1], 1);
  EXPECT_EQ(c[199], 3);
  LatencyHistogram small;
  small.add(1'000);
  EXPECT_EQ(small.coarse(5.0, 200).size(), 1u) << "trailing empty bins are cut";
}

TEST(LatencyHistogram, AReaderRacingTheWriterSeesConsistentFigures) {
  LatencyHistogram h;
  std::atomic<bool> done{false};
  std::thread writer([&] {
    for (int i = 0; i < 200'000; ++i) h.add((i % 1000) * 100);
    done = true;
  });
  while (!done) {
    const auto p = h.percentiles();
    EXPECT_LE(p.p50, p.p99);
    EXPECT_LE(p.p99, p.max + 1e-9);
  }
  writer.join();
  EXPECT_EQ(h.count(), 200'000);
  EXPECT_DOUBLE_EQ(h.percentiles().max, 99.9);
}

}  // namespace

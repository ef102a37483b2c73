// The pure part of studies: axis values, grid indexing, Monte-Carlo draws and shard ranges.
#include "experiment/study.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <set>

using namespace pealab::study;

TEST(Study, LinspaceAndLogspaceHitTheirEnds) {
  const auto l = linspace(1.0, 2.0, 5);
  ASSERT_EQ(l.size(), 5u);
  EXPECT_EQ(l.front(), 1.0);
  EXPECT_EQ(l.back(), 2.0);
  EXPECT_DOUBLE_EQ(l[2], 1.5);
  EXPECT_EQ(linspace(3.0, 9.0, 1), std::vector<double>{3.0});
  const auto g = logspace(0.0, 2.0, 3);
  EXPECT_DOUBLE_EQ(g[0], 1.0);
  EXPECT_DOUBLE_EQ(g[1], 10.0);
  EXPECT_DOUBLE_EQ(g[2], 100.0);
}

TEST(Study, GridIndexIsMixedRadixLastAxisFastest) {
  const std::vector<std::size_t> sizes{2, 3};
  EXPECT_EQ(grid_size(sizes), 6u);
  EXPECT_EQ(grid_index(0, sizes), (std::vector<std::size_t>{0, 0}));
  EXPECT_EQ(grid_index(1, sizes), (std::vector<std::size_t>{0, 1}));
  EXPECT_EQ(grid_index(3, sizes), (std::vector<std::size_t>{1, 0}));
  EXPECT_EQ(grid_index(5, sizes), (std::vector<std::size_t>{1, 2}));
  EXPECT_EQ(grid_size(std::vector<std::size_t>{4, 0}), 0u);
  const std::vector<std::size_t> huge{SIZE_MAX / 2, 3};
  EXPECT_EQ(grid_size(huge), SIZE_MAX);  // saturates, never wraps around
}

TEST(Study, DrawsArePureFunctionsOfTheirCoordinates) {
  EXPECT_EQ(unit_uniform(1, 5, 0), unit_uniform(1, 5, 0));
  EXPECT_NE(unit_uniform(1, 5, 0), unit_uniform(2, 5, 0));
  EXPECT_NE(unit_uniform(1, 5, 0), unit_uniform(1, 6, 0));
  EXPECT_NE(unit_uniform(1, 5, 0), unit_uniform(1, 5, 1));
  const Distribution rel{Distribution::Kind::kRelative, 0.2, 0.0};
  const Distribution uni{Distribution::Kind::kUniform, -1.0, 3.0};
  const Distribution nor{Distribution::Kind::kNormal, 10.0, 2.0};
  double sum = 0, sum2 = 0, lo = 1e9, hi = -1e9;
  const int n = 20000;
  for (int k = 0; k < n; ++k) {
    const double r = draw(rel, 100.0, 7, k, 0);
    EXPECT_GE(r, 80.0);
    EXPECT_LT(r, 120.0);
    const double u = draw(uni, 0.0, 7, k, 1);
    lo = std::min(lo, u);
    hi = std::max(hi, u);
    const double z = draw(nor, 0.0, 7, k, 2);
    sum += z;
    sum2 += z * z;
  }
  EXPECT_GE(lo, -1.0);
  EXPECT_LT(hi, 3.0);
  EXPECT_LT(lo, -0.99);
  EXPECT_GT(hi, 2.99);
  const double mean = sum / n, sd = std::sqrt(sum2 / n - mean * mean);
  EXPECT_NEAR(mean, 10.0, 0.05);  // 4 standard errors (2 / sqrt(20000) = 0.014)
  EXPECT_NEAR(sd, 2.0, 0.05);
}

TEST(Study, ShardRangesCoverEveryPointOnce) {
  const auto r = shard_ranges(10, 3);
  ASSERT_EQ(r.size(), 3u);
  EXPECT_EQ(r[0], (std::pair<std::size_t, std::size_t>{0, 4}));
  EXPECT_EQ(r[1], (std::pair<std::size_t, std::size_t>{4, 7}));
  EXPECT_EQ(r[2], (std::pair<std::size_t, std::size_t>{7, 10}));
  EXPECT_THROW(shard_ranges(10, 0), std::invalid_argument);
}

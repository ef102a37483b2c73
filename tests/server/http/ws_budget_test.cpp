// WsBudget: one byte budget for every viewer; over it, the slowest holder is evicted and a
// droppable message is refused.
#include "http/ws_budget.hpp"

#include <gtest/gtest.h>

#include <thread>

namespace pealab::http {
namespace {

TEST(WsBudgetTest, GrantsWithinTheBudgetAndReleases) {
  WsBudget b(1000);
  int evicted = 0;
  const auto a = b.join([&] { ++evicted; });
  EXPECT_TRUE(b.acquire(a, 600, false));
  EXPECT_TRUE(b.acquire(a, 400, false));
  EXPECT_EQ(b.used(), 1000u);
  b.release(a, 1000);
  EXPECT_EQ(b.used(), 0u);
  EXPECT_EQ(evicted, 0);
}

TEST(WsBudgetTest, OverTheBudgetEvictsTheLongestHolderAndDropsTheFrame) {
  WsBudget b(1000);
  int evicted_old = 0, evicted_new = 0, evicted_me = 0;
  const auto old_one = b.join([&] { ++evicted_old; });
  const auto new_one = b.join([&] { ++evicted_new; });
  const auto me = b.join([&] { ++evicted_me; });
  EXPECT_TRUE(b.acquire(old_one, 400, false));  // stuck since first
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  EXPECT_TRUE(b.acquire(new_one, 400, false));
  EXPECT_FALSE(b.acquire(me, 300, false)) << "a droppable frame is refused";
  EXPECT_EQ(evicted_old, 1) << "the viewer holding bytes the longest is closed";
  EXPECT_EQ(evicted_new, 0);
  EXPECT_EQ(evicted_me, 0);
  EXPECT_EQ(b.used(), 800u);
  EXPECT_TRUE(b.acquire(me, 300, true)) << "messages that must not drop are granted anyway";
  EXPECT_EQ(evicted_new, 1) << "and the next slowest goes";
  EXPECT_FALSE(b.acquire(me, 1, false));
  EXPECT_EQ(evicted_old, 1) << "evicted at most once";
  b.leave(old_one);
  b.leave(new_one);
  EXPECT_EQ(b.used(), 300u) << "leaving returns what a viewer held";
  EXPECT_EQ(b.evictions(), 2u);
}

TEST(WsBudgetTest, AViewerHoldingBytesForLessThanTheMinimumStallIsNotClosed) {
  // A reading viewer whose write is merely slow (a busy client) is not taken for a stalled one.
  WsBudget b(1000, std::chrono::milliseconds(200));
  int evicted_slow = 0;
  const auto slow = b.join([&] { ++evicted_slow; });
  const auto me = b.join([] {});
  EXPECT_TRUE(b.acquire(slow, 800, false));
  EXPECT_FALSE(b.acquire(me, 300, false)) << "over the budget: the droppable frame is refused";
  EXPECT_EQ(evicted_slow, 0) << "holding for less than 200 ms is not a stall";
  std::this_thread::sleep_for(std::chrono::milliseconds(250));
  EXPECT_FALSE(b.acquire(me, 300, false));
  EXPECT_EQ(evicted_slow, 1) << "held past the minimum stall: closed";
  b.release(slow, 800);
  EXPECT_TRUE(b.acquire(me, 300, false));
  EXPECT_EQ(evicted_slow, 1);
}

}  // namespace
}  // namespace pealab::http

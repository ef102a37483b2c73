// WorkPool: bounded (refuses beyond max_pending, never queues without limit), runs every
// accepted job, join() waits for them.
#include "http/work_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <future>

namespace pealab::http {
namespace {

TEST(WorkPoolTest, RefusesBeyondItsBoundAndRunsWhatItTook) {
  WorkPool pool("test", 2, 4);
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::atomic<int> ran{0};
  int accepted = 0;
  for (int i = 0; i < 10; ++i)
    if (pool.post([&, gate] {
          gate.wait();
          ++ran;
        }))
      ++accepted;
  EXPECT_EQ(accepted, 4) << "2 running + 2 queued, then refused";
  EXPECT_EQ(pool.refused(), 6u);
  EXPECT_EQ(pool.pending(), 4u);
  release.set_value();
  pool.join();
  EXPECT_EQ(ran.load(), 4);
  EXPECT_EQ(pool.pending(), 0u);
  EXPECT_FALSE(pool.post([] {})) << "a joined pool takes nothing";
}

TEST(WorkPoolTest, AJobThatThrowsDoesNotEndTheThread) {
  WorkPool pool("test", 1, 8);
  std::promise<int> done;
  EXPECT_TRUE(pool.post([] { throw std::runtime_error("boom"); }));
  EXPECT_TRUE(pool.post([&] { done.set_value(7); }));
  EXPECT_EQ(done.get_future().get(), 7);
}

}  // namespace
}  // namespace pealab::http

// WorkPool: bounded (refuses beyond max_pending, never queues without limit), runs every
// accepted job, join() waits for them; parallel_for runs every index once, on idle threads of
// the caller's pool too, and never waits for a helper that a busy pool has not started.
#include "http/work_pool.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <future>
#include <mutex>
#include <set>
#include <stdexcept>
#include <thread>
#include <vector>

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

TEST(WorkPoolTest, ParallelForOffAPoolRunsEveryIndexInOrderOnTheCaller) {
  std::vector<std::size_t> seen;
  const auto caller = std::this_thread::get_id();
  WorkPool::parallel_for(5, [&](std::size_t i) {
    EXPECT_EQ(std::this_thread::get_id(), caller);
    seen.push_back(i);
  });
  EXPECT_EQ(seen, (std::vector<std::size_t>{0, 1, 2, 3, 4}));
  WorkPool::parallel_for(0, [](std::size_t) { FAIL() << "no index"; });
}

TEST(WorkPoolTest, ParallelForOnAPoolUsesItsIdleThreads) {
  WorkPool pool("test", 2, 8);
  std::promise<void> finished;
  std::vector<int> count(64, 0);
  std::set<std::thread::id> threads;
  std::mutex m;
  std::condition_variable seen_two;
  ASSERT_TRUE(pool.post([&] {
    WorkPool::parallel_for(count.size(), [&](std::size_t i) {
      std::unique_lock lock(m);
      ++count[i];
      threads.insert(std::this_thread::get_id());
      seen_two.notify_all();
      // The first index (the caller's) waits for the helper to take one: the helper exists.
      if (i == 0) seen_two.wait_for(lock, std::chrono::seconds(10), [&] { return threads.size() == 2; });
    });
    finished.set_value();
  }));
  ASSERT_EQ(finished.get_future().wait_for(std::chrono::seconds(30)), std::future_status::ready);
  for (int c : count) EXPECT_EQ(c, 1);
  EXPECT_EQ(threads.size(), 2u) << "the caller and the pool's other thread";
}

TEST(WorkPoolTest, ParallelForOnABusyPoolDoesNotWaitForHelpers) {
  WorkPool pool("test", 2, 8);
  std::promise<void> release;
  std::shared_future<void> gate = release.get_future().share();
  std::promise<void> blocked;
  ASSERT_TRUE(pool.post([&, gate] {
    blocked.set_value();
    gate.wait();  // holds the pool's other thread
  }));
  blocked.get_future().wait();
  std::promise<int> done;
  ASSERT_TRUE(pool.post([&] {
    std::atomic<int> ran{0};
    WorkPool::parallel_for(16, [&](std::size_t) { ++ran; });
    done.set_value(ran.load());
  }));
  auto f = done.get_future();
  ASSERT_EQ(f.wait_for(std::chrono::seconds(30)), std::future_status::ready) << "ran alone, without its helper";
  EXPECT_EQ(f.get(), 16);
  EXPECT_EQ(pool.refused(), 0u);
  release.set_value();
}

TEST(WorkPoolTest, ParallelForRethrowsAfterEveryIndexRan) {
  WorkPool pool("test", 2, 8);
  std::promise<std::string> error;
  std::atomic<int> ran{0};
  ASSERT_TRUE(pool.post([&] {
    try {
      WorkPool::parallel_for(32, [&](std::size_t i) {
        ++ran;
        if (i == 7) throw std::runtime_error("index 7");
      });
      error.set_value("none");
    } catch (const std::exception& e) {
      error.set_value(e.what());
    }
  }));
  EXPECT_EQ(error.get_future().get(), "index 7");
  EXPECT_EQ(ran.load(), 32);
}

}  // namespace
}  // namespace pealab::http

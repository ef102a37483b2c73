// BufferPool keeps large buffers for reuse, hands out the smallest that fits, and stays within
// its bounds (small and huge buffers are freed, not kept).
#include "http/buffer_pool.hpp"

#include <gtest/gtest.h>

namespace pealab::http {
namespace {

std::string sized(std::size_t capacity) {
  std::string s;
  s.reserve(capacity);
  return s;
}

TEST(BufferPoolTest, GivesBackTheSmallestKeptBufferThatFits) {
  BufferPool pool;
  pool.give(sized(4 << 20));
  pool.give(sized(1 << 20));
  pool.give(sized(2 << 20));
  EXPECT_EQ(pool.buffers(), 3u);
  std::string s = pool.take(1'500'000);
  EXPECT_GE(s.capacity(), std::size_t{2} << 20);
  EXPECT_LT(s.capacity(), std::size_t{4} << 20) << "the 2 MiB one";
  EXPECT_EQ(pool.buffers(), 2u);
  const char* data = s.data();
  s.assign(1000, 'x');
  pool.give(std::move(s));
  std::string again = pool.take(1'500'000);
  EXPECT_EQ(again.data(), data) << "the same memory";
  EXPECT_EQ(again.size(), 1000u) << "as its last user left it";
  std::string fresh = pool.take(8 << 20);
  EXPECT_TRUE(fresh.empty());
  EXPECT_GE(fresh.capacity(), std::size_t{8} << 20);
  EXPECT_EQ(pool.take(100).capacity() < BufferPool::kMinKept, true) << "small requests never take a kept buffer";
}

TEST(BufferPoolTest, StaysWithinItsBounds) {
  BufferPool pool;
  pool.give(sized(1000));
  pool.give(sized(BufferPool::kMaxKept + 1));
  EXPECT_EQ(pool.buffers(), 0u) << "too small or too large to keep";
  for (std::size_t i = 0; i < BufferPool::kMaxBuffers + 5; ++i) pool.give(sized(BufferPool::kMinKept));
  EXPECT_EQ(pool.buffers(), BufferPool::kMaxBuffers);
  BufferPool big;
  for (int i = 0; i < 8; ++i) big.give(sized(BufferPool::kMaxKept));
  EXPECT_LE(big.bytes(), BufferPool::kMaxBytes);
  EXPECT_EQ(big.buffers(), BufferPool::kMaxBytes / BufferPool::kMaxKept);
}

}  // namespace
}  // namespace pealab::http

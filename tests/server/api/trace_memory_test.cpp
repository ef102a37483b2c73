// A large trace answer holds its own text and little more: the pieces formatted at once (in
// parallel) are a few MiB whatever the answer's size, never a second copy of the whole answer.
// Every allocation of this test binary is counted (operator new replaced below), so the peak of
// bytes held while one answer is built is exact, not a noisy RSS reading.
#include <malloc.h>

#include <gtest/gtest.h>

#include <atomic>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <future>
#include <new>
#include <string>

#include "api/trace_table.hpp"
#include "http/work_pool.hpp"
#include "json/number_text.hpp"

namespace {
std::atomic<std::size_t> g_held{0}, g_peak{0};

void* counted(std::size_t n) {
  void* p = std::malloc(n ? n : 1);
  if (!p) throw std::bad_alloc();
  const std::size_t now = g_held.fetch_add(malloc_usable_size(p)) + malloc_usable_size(p);
  for (std::size_t peak = g_peak.load(); now > peak && !g_peak.compare_exchange_weak(peak, now);) {
  }
  return p;
}
void uncounted(void* p) noexcept {
  if (!p) return;
  g_held.fetch_sub(malloc_usable_size(p));
  std::free(p);
}
}  // namespace

void* operator new(std::size_t n) { return counted(n); }
void* operator new[](std::size_t n) { return counted(n); }
void operator delete(void* p) noexcept { uncounted(p); }
void operator delete[](void* p) noexcept { uncounted(p); }
void operator delete(void* p, std::size_t) noexcept { uncounted(p); }
void operator delete[](void* p, std::size_t) noexcept { uncounted(p); }

using namespace pealab::api;

namespace {
constexpr std::size_t kRows = 500'000;  // x 4 channels: 2e6 numbers, about 40 MB of text

TraceTable table() {
  TraceTable t;
  t.names = {"t", "xd", "x", "u"};
  t.columns.resize(4);
  for (std::size_t i = 0; i < kRows; ++i) {
    const double s = static_cast<double>(i) * 1e-4;
    t.columns[0].push_back(s);
    t.columns[1].push_back(10 + 10 * std::sin(6.283185307179586 * s));
    t.columns[2].push_back(10 + 10 * std::sin(6.283185307179586 * s - 0.01) + 1e-3 * std::cos(77 * s));
    t.columns[3].push_back(4.5 * std::cos(6.283185307179586 * s) - 0.25);
  }
  return t;
}

// Bytes held beyond `before` at the peak while `build` runs on a pool's thread (where the pieces
// are formatted in parallel), and the text it built.
std::pair<std::size_t, std::string> peak_while(const std::function<std::string()>& build) {
  pealab::http::WorkPool pool("test", 2, 8);
  std::promise<std::string> done;
  auto result = done.get_future();
  const std::size_t before = g_held.load();
  g_peak.store(before);
  EXPECT_TRUE(pool.post([&] { done.set_value(build()); }));
  std::string text = result.get();
  return {g_peak.load() - before, std::move(text)};
}

constexpr std::size_t kSlack = std::size_t{16} << 20;  // pieces in flight, the pool's kept buffers
}  // namespace

TEST(TraceMemory, LargeJsonHoldsLittleBesidesItsText) {
  const TraceTable t = table();
  const auto [peak, text] = peak_while([&] {
    std::string out = "{\"columns\":";
    append_columns_json(out, t);
    out.push_back('}');
    return out;
  });
  ASSERT_GT(text.size(), std::size_t{30} << 20);
  const std::size_t values = 4 * kRows;
  EXPECT_LE(text.capacity(), values * (pealab::json::kMaxNumberChars + 1) + 4096) << "room for every number at its longest";
  EXPECT_LE(peak, text.capacity() + kSlack) << "held at once while building a " << text.size() << "-byte answer";
}

TEST(TraceMemory, LargeCsvHoldsLittleBesidesItsText) {
  const TraceTable t = table();
  const auto [peak, text] = peak_while([&] { return to_csv(t); });
  ASSERT_GT(text.size(), std::size_t{30} << 20);
  const std::size_t values = 4 * kRows;
  EXPECT_LE(text.capacity(), values * (pealab::json::kMaxNumberChars + 1) + 4096) << "room for every number at its longest";
  EXPECT_LE(peak, text.capacity() + kSlack) << "held at once while building a " << text.size() << "-byte answer";
}

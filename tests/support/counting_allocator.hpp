#pragma once
// Replaces the global operator new with a counting one (Drake's LimitMalloc idea). Include it in
// exactly one source file of a test binary; AllocationGuard counts what happens in its scope.
#include <atomic>
#include <cstdlib>
#include <new>

namespace pealab::testing {
inline std::atomic<long> g_allocations{0};

/// Counts the allocations made since its construction.
class AllocationGuard {
 public:
  AllocationGuard() : start_(g_allocations.load()) {}
  long count() const { return g_allocations.load() - start_; }

 private:
  long start_;
};
}  // namespace pealab::testing

void* operator new(std::size_t n) {
  pealab::testing::g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

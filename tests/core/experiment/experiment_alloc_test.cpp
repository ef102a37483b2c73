// Proves the step loop is allocation-free: a counting global operator new (Drake's LimitMalloc
// idea) wraps Experiment::advance().
#include <gtest/gtest.h>

#include <atomic>
#include <cstdlib>
#include <new>

#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"

namespace {
std::atomic<long> g_allocations{0};
}

void* operator new(std::size_t n) {
  g_allocations.fetch_add(1, std::memory_order_relaxed);
  if (void* p = std::malloc(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }

namespace pealab {
namespace {

class AllocationGuard {
 public:
  AllocationGuard() : start_(g_allocations.load()) {}
  long count() const { return g_allocations.load() - start_; }

 private:
  long start_;
};

TEST(ExperimentAllocations, GuardCountsAllocations) {
  AllocationGuard guard;
  void* p = ::operator new(16);  // a direct call: not elidable like a new-expression
  asm volatile("" : : "r"(p) : "memory");
  ::operator delete(p);
  EXPECT_EQ(guard.count(), 1);  // the guard itself can fail
}

TEST(ExperimentAllocations, StepLoopAllocatesNothing) {
  for (const Scenario& s : paper_scenarios()) {
    auto cfg = s.config;
    cfg.backend.noise_std = 0.002;
    Experiment e(cfg);  // setup may allocate
    AllocationGuard guard;
    e.run();
    EXPECT_EQ(guard.count(), 0) << s.id;
    EXPECT_EQ(e.status(), RunStatus::kCompleted);
  }
}

TEST(ExperimentAllocations, DivergenceReasonDoesNotAllocate) {
  ExperimentConfig c;
  c.reference.offset = 1e5;
  Experiment e(c);
  AllocationGuard guard;
  e.run();
  EXPECT_EQ(e.status(), RunStatus::kDiverged);
  EXPECT_EQ(guard.count(), 0);
}

}  // namespace
}  // namespace pealab

#pragma once
// The control block of the test-only `loopback` stage backend (test_only_backend.cpp): tests make
// its far side misbehave and read what went on its wire.
#include <atomic>
#include <cstdint>
#include <mutex>
#include <vector>

namespace pealab::testing {

struct LoopbackControl {
  std::atomic<std::int64_t> fault_from{-1};     // replies from this sample on carry a far-side fault
  std::atomic<std::int64_t> rail_from{-1};      // ... read at the ADC's rail
  std::atomic<std::int64_t> mismatch_from{-1};  // ... report another applied code than commanded
  std::atomic<std::int64_t> drop_from{-1};      // ... bring no measurement
  std::atomic<bool> idle_fault{false};          // hold_safe answers with a fault still set
  std::atomic<bool> silent{false};              // hold_safe gets no answer
  std::atomic<bool> fail_open{false};
  std::atomic<int> opens{0}, safes{0};
  std::mutex mutex;
  std::vector<double> wire;  // every output sent (begin, commands, safe), in order

  void reset() {
    fault_from = rail_from = mismatch_from = drop_from = -1;
    idle_fault = silent = fail_open = false;
    opens = safes = 0;
    std::lock_guard lock(mutex);
    wire.clear();
  }
  std::vector<double> wire_copy() {
    std::lock_guard lock(mutex);
    return wire;
  }
};

LoopbackControl& loopback_control();

}  // namespace pealab::testing

#pragma once
// The clock of everything real-time: CLOCK_MONOTONIC in nanoseconds (absolute deadlines, latency
// figures, supervisor timeouts). Never allocates or locks.
#include <time.h>

#include <cstdint>

namespace pealab::realtime {

inline std::int64_t monotonic_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

}  // namespace pealab::realtime

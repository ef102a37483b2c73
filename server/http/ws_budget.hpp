#pragma once
// One byte budget for the serialized WebSocket messages of all viewers together. A viewer
// accounts the message it is writing (and what it has queued) here; when the total would pass
// the budget, the viewer that has been holding bytes the longest (the slowest: its socket stopped
// draining first) is evicted (closed) and the caller is told to drop its droppable frame. So
// N viewers that stop reading pin at most the budget, not N catch-up frames.
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <mutex>

namespace pealab::http {

class WsBudget {
 public:
  using Id = std::uint64_t;
  using Clock = std::chrono::steady_clock;

  /// `min_stall`: a viewer is taken for one that stopped reading only once it has held bytes
  /// that long without a pause. A reading viewer's write can take a while on a loaded machine
  /// (its client is busy); before anyone has stalled that long, an over-budget droppable frame
  /// is only refused, nobody is closed.
  explicit WsBudget(std::size_t budget_bytes, Clock::duration min_stall = Clock::duration::zero())
      : budget_(budget_bytes), min_stall_(min_stall) {}

  /// Registers a viewer; `evict` is called (from any thread, at most once) to close it.
  Id join(std::function<void()> evict);
  void leave(Id id);
  /// Accounts `bytes` more for `id`. Over the budget: evicts the slowest other viewer holding
  /// bytes, and returns false without accounting unless `force` (messages that must not drop).
  bool acquire(Id id, std::size_t bytes, bool force);
  void release(Id id, std::size_t bytes);

  std::size_t used() const;
  std::size_t budget() const noexcept { return budget_; }
  std::uint64_t evictions() const;

 private:
  struct Viewer {
    std::function<void()> evict;
    std::size_t held = 0;
    Clock::time_point since{};  // when `held` last went from 0 to > 0
    bool evicted = false;
  };
  const std::size_t budget_;
  const Clock::duration min_stall_;
  mutable std::mutex mutex_;
  std::map<Id, Viewer> viewers_;
  std::size_t used_ = 0;
  Id next_ = 1;
  std::uint64_t evictions_ = 0;
};

}  // namespace pealab::http

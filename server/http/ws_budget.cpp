#include "http/ws_budget.hpp"

namespace pealab::http {

WsBudget::Id WsBudget::join(std::function<void()> evict) {
  std::lock_guard lock(mutex_);
  const Id id = next_++;
  viewers_[id].evict = std::move(evict);
  return id;
}

void WsBudget::leave(Id id) {
  std::lock_guard lock(mutex_);
  auto it = viewers_.find(id);
  if (it == viewers_.end()) return;
  used_ -= it->second.held;
  viewers_.erase(it);
}

bool WsBudget::acquire(Id id, std::size_t bytes, bool force) {
  std::function<void()> evict;
  bool granted = true;
  {
    std::lock_guard lock(mutex_);
    auto me = viewers_.find(id);
    if (me == viewers_.end()) return false;
    if (used_ + bytes > budget_) {
      // The slowest: holding bytes since the earliest time (a reading viewer's writes finish
      // within milliseconds, so its `held` keeps returning to 0).
      // Only one that has held bytes for at least min_stall_ counts as stalled.
      const auto stalled_before = Clock::now() - min_stall_;
      Viewer* slowest = nullptr;
      for (auto& [vid, v] : viewers_)
        if (vid != id && !v.evicted && v.held > 0 && v.since <= stalled_before &&
            (!slowest || v.since < slowest->since))
          slowest = &v;
      if (slowest) {
        slowest->evicted = true;
        ++evictions_;
        evict = slowest->evict;
      }
      granted = force;
    }
    if (granted) {
      if (me->second.held == 0) me->second.since = Clock::now();
      me->second.held += bytes;
      used_ += bytes;
    }
  }
  if (evict) evict();  // posts a close to that viewer's strand; outside the lock
  return granted;
}

void WsBudget::release(Id id, std::size_t bytes) {
  std::lock_guard lock(mutex_);
  auto it = viewers_.find(id);
  if (it == viewers_.end()) return;
  bytes = std::min(bytes, it->second.held);
  it->second.held -= bytes;
  used_ -= bytes;
}

std::size_t WsBudget::used() const {
  std::lock_guard lock(mutex_);
  return used_;
}

std::uint64_t WsBudget::evictions() const {
  std::lock_guard lock(mutex_);
  return evictions_;
}

}  // namespace pealab::http

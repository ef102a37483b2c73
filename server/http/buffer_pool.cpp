#include "http/buffer_pool.hpp"

#include <utility>

namespace pealab::http {

BufferPool& BufferPool::shared() {
  static BufferPool pool;
  return pool;
}

std::string BufferPool::take(std::size_t capacity) {
  std::string s;
  if (capacity >= kMinKept) {
    std::lock_guard lock(mutex_);
    std::size_t best = kept_.size();
    for (std::size_t i = 0; i < kept_.size(); ++i)
      if (kept_[i].capacity() >= capacity && (best == kept_.size() || kept_[i].capacity() < kept_[best].capacity()))
        best = i;
    if (best < kept_.size()) {
      std::swap(kept_[best], kept_.back());
      s = std::move(kept_.back());
      kept_.pop_back();
      bytes_ -= s.capacity();
    }
  }
  s.reserve(capacity);
  return s;
}

void BufferPool::give(std::string&& s) {
  const std::size_t c = s.capacity();
  if (c < kMinKept || c > kMaxKept) return;  // s is freed by its owner
  std::lock_guard lock(mutex_);
  if (kept_.size() >= kMaxBuffers || bytes_ + c > kMaxBytes) return;
  bytes_ += c;
  kept_.push_back(std::move(s));
}

std::size_t BufferPool::buffers() const {
  std::lock_guard lock(mutex_);
  return kept_.size();
}

std::size_t BufferPool::bytes() const {
  std::lock_guard lock(mutex_);
  return bytes_;
}

}  // namespace pealab::http

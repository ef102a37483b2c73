#pragma once
// Large strings kept for the next large answer. A written answer's body comes back here, and the
// next large answer (a full trace as JSON or CSV) is built in it: its pages are already mapped,
// where a fresh buffer costs a page fault per 4 KiB on first write (about 5 us each on a VM:
// 3.6 ms for a 3 MB trace). Bounded: buffers of 256 KiB to 32 MiB, at most 24 of them and
// 64 MiB together; beyond, a returned buffer is freed.
#include <cstddef>
#include <mutex>
#include <string>
#include <vector>

namespace pealab::http {

class BufferPool {
 public:
  static constexpr std::size_t kMinKept = std::size_t{256} << 10, kMaxKept = std::size_t{32} << 20;
  static constexpr std::size_t kMaxBuffers = 24, kMaxBytes = std::size_t{64} << 20;

  /// The process's pool (the HTTP sessions give written bodies back to it).
  static BufferPool& shared();

  /// A string with room for at least `capacity` characters: the smallest kept buffer that fits
  /// (holding what its last user left, size included: overwrite or clear it; its pages are
  /// mapped up to that size), else a new empty one.
  std::string take(std::size_t capacity);
  /// Keeps `s` (its capacity) for a later take() when it is within the bounds; else frees it.
  void give(std::string&& s);

  /// Buffers and bytes (capacity) kept now.
  std::size_t buffers() const;
  std::size_t bytes() const;

 private:
  mutable std::mutex mutex_;
  std::vector<std::string> kept_;
  std::size_t bytes_ = 0;
};

}  // namespace pealab::http

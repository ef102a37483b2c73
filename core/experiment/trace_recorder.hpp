#pragma once
#include <cstddef>
#include <span>
#include <string>
#include <vector>

namespace pealab {

/// Column-major sample storage, allocated once for the whole run; `push()` never allocates.
class TraceRecorder {
 public:
  TraceRecorder(std::vector<std::string> channels, std::size_t capacity)
      : names_(std::move(channels)), capacity_(capacity), data_(names_.size() * capacity) {}

  /// Real-time: writable storage of channel i, for the loop that owns the recorder; values
  /// written at index size() become visible with commit_row().
  double* column_data(std::size_t i) noexcept { return data_.data() + i * capacity_; }
  /// Real-time: marks the row at index size() as written. Ignored when full.
  void commit_row() noexcept {
    if (size_ < capacity_) ++size_;
  }

  std::size_t size() const noexcept { return size_; }
  std::size_t capacity() const noexcept { return capacity_; }
  const std::vector<std::string>& channels() const noexcept { return names_; }
  /// Index of a channel, or -1.
  int channel_index(const std::string& name) const noexcept {
    for (std::size_t i = 0; i < names_.size(); ++i)
      if (names_[i] == name) return static_cast<int>(i);
    return -1;
  }
  /// Recorded samples of channel i.
  std::span<const double> channel(std::size_t i) const noexcept {
    return {data_.data() + i * capacity_, size_};
  }
  /// Recorded samples of a named channel (empty if unknown).
  std::span<const double> channel(const std::string& name) const noexcept {
    const int i = channel_index(name);
    return i < 0 ? std::span<const double>{} : channel(static_cast<std::size_t>(i));
  }

 private:
  std::vector<std::string> names_;
  std::size_t capacity_;
  std::size_t size_ = 0;
  std::vector<double> data_;
};

}  // namespace pealab

#include "json/number_text.hpp"

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>

namespace pealab::json {

NumberTexts::NumberTexts() : entries_(new Entry[std::size_t{1} << kBits]()) {}

char* NumberTexts::write(char* p, double v) {
  const auto bits = std::bit_cast<std::uint64_t>(v);
  // Fibonacci hashing: the top bits of bits * 2^64/phi spread nearby doubles over the table.
  Entry& e = entries_[(bits * 0x9E3779B97F4A7C15ull) >> (64 - kBits)];
  if (e.size == 0 || e.bits != bits) {
    const auto r = std::to_chars(e.text, e.text + kMaxNumberChars, v);
    e.size = static_cast<std::uint8_t>(r.ptr - e.text);
    e.bits = bits;
  }
  std::memcpy(p, e.text, kMaxNumberChars);  // a fixed size: one unaligned copy, no call
  return p + e.size;
}

char* NumberTexts::write_json(char* p, double v) {
  if (!std::isfinite(v)) {
    std::memcpy(p, "null", 4);
    return p + 4;
  }
  return write(p, v);
}

}  // namespace pealab::json

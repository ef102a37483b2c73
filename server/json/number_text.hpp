#pragma once
// The shortest round-trip text of doubles, written fast: std::to_chars's text (the shortest
// digits that read back as the same double; fixed or exponent form, whichever is shorter), with
// the texts of recently written values remembered, since recorded channels repeat values a lot
// (converter codes, held commands, the settle's zeros).
#include <cstddef>
#include <cstdint>
#include <memory>

namespace pealab::json {

/// The longest text to_chars gives a double ("-2.2250738585072014e-308").
inline constexpr std::size_t kMaxNumberChars = 24;

/// Writes doubles as std::to_chars does, remembering recent texts (one instance per thread:
/// it is not shared). Each write copies kMaxNumberChars bytes, so the destination must have that
/// much room even for a short text; the returned pointer is just past the text.
class NumberTexts {
 public:
  NumberTexts();
  /// to_chars's text of `v` ("nan", "inf", "-inf" for those), at `p`.
  char* write(char* p, double v);
  /// JSON: the same for a finite `v`, null otherwise.
  char* write_json(char* p, double v);

 private:
  struct Entry {
    std::uint64_t bits;
    std::uint8_t size;  // 0: empty
    char text[kMaxNumberChars];
  };
  static constexpr int kBits = 11;  // 2,048 entries (80 KiB)
  std::unique_ptr<Entry[]> entries_;
};

}  // namespace pealab::json

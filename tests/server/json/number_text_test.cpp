// NumberTexts writes exactly std::to_chars's shortest round-trip text, whatever its cache holds
// (hits, collisions, every kind of double), and JSON's null for non-finite values; CSV rows are
// the text write_csv has always written.
#include "json/number_text.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "json/trace_csv.hpp"

namespace pealab::json {
namespace {

std::string reference(double v) {
  char buf[64];
  const auto r = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, r.ptr);
}

std::string written(NumberTexts& texts, double v, bool json = false) {
  char buf[kMaxNumberChars + 8];
  std::memset(buf, '#', sizeof buf);
  char* e = json ? texts.write_json(buf, v) : texts.write(buf, v);
  return std::string(buf, e);
}

std::vector<double> awkward_doubles() {
  constexpr double inf = std::numeric_limits<double>::infinity();
  std::vector<double> v{0.0, -0.0, 1.0, -1.0, 0.1, 0.2, 0.0002, -0.0008, 1e-5, 123456789012345680000.0, 1e20, 1e21,
                        5e-324, -2.2250738585072014e-308, std::numeric_limits<double>::max(),
                        std::numeric_limits<double>::lowest(), std::numeric_limits<double>::min(), inf, -inf,
                        std::numeric_limits<double>::quiet_NaN(), -std::numeric_limits<double>::quiet_NaN(),
                        19.999999999999986, 10.309605554283971, 4.5002};
  std::mt19937_64 rng(42);
  for (int i = 0; i < 200'000; ++i) v.push_back(std::bit_cast<double>(rng()));  // every exponent, subnormals, NaNs
  std::uniform_real_distribution<double> um(-25.0, 25.0);
  for (int i = 0; i < 50'000; ++i) v.push_back(um(rng));
  for (int k = 0; k < 50'000; ++k) v.push_back((k - 5000) * 0.0002);  // a time ramp
  return v;
}

TEST(NumberTexts, WritesToCharsTextForEveryDoubleAndRepeat) {
  NumberTexts texts;
  const auto values = awkward_doubles();
  for (int pass = 0; pass < 2; ++pass)  // the second pass meets the cache's entries (and its collisions)
    for (double v : values) ASSERT_EQ(written(texts, v), reference(v)) << std::bit_cast<std::uint64_t>(v);
  // Alternating values that share a cache slot or not, and the longest text.
  for (int i = 0; i < 1000; ++i) {
    const double v = i % 2 ? -2.2250738585072014e-308 : 0.30000000000000004 * i;
    ASSERT_EQ(written(texts, v), reference(v));
  }
  EXPECT_EQ(reference(-2.2250738585072014e-308).size(), kMaxNumberChars);
}

TEST(NumberTexts, JsonHasNullForNonFiniteAndReadsBackBitForBit) {
  NumberTexts texts;
  EXPECT_EQ(written(texts, std::nan(""), true), "null");
  EXPECT_EQ(written(texts, -std::numeric_limits<double>::infinity(), true), "null");
  EXPECT_EQ(written(texts, 0.5, true), "0.5");
  for (double v : awkward_doubles()) {
    if (!std::isfinite(v)) continue;
    const std::string s = written(texts, v, true);
    double back = 0;
    const auto r = std::from_chars(s.data(), s.data() + s.size(), back);
    ASSERT_EQ(r.ptr, s.data() + s.size()) << s;
    ASSERT_EQ(std::bit_cast<std::uint64_t>(back), std::bit_cast<std::uint64_t>(v)) << s;
  }
}

TEST(TraceCsv, RowsAreTheTextOfOneRowPerSample) {
  const std::vector<double> t{0.0, 0.0002, 0.0004}, x{1.0 / 3.0, NAN, -0.0};
  const std::vector<std::span<const double>> cols{t, x};
  std::ostringstream os;
  write_csv(os, {"t", "x"}, cols);
  EXPECT_EQ(os.str(), "t,x\n0,0.3333333333333333\n2e-04,nan\n4e-04,-0\n");
  NumberTexts texts;
  std::string buf(csv_rows_room(2, 2), '\0');
  const char* e = write_csv_rows(buf.data(), cols, 1, 3, texts);
  EXPECT_EQ(std::string(static_cast<const char*>(buf.data()), e), "2e-04,nan\n4e-04,-0\n");
  EXPECT_EQ(csv_header({"t", "x"}), "t,x\n");
}

}  // namespace
}  // namespace pealab::json

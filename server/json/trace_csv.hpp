#pragma once
#include <cstddef>
#include <ostream>
#include <span>
#include <string>
#include <vector>

#include "json/number_text.hpp"

namespace pealab::json {

/// Writes columns as CSV: a header row of names, then one row per sample, each number in its
/// shortest round-trip form (so a CSV read back gives the same doubles).
void write_csv(std::ostream& os, const std::vector<std::string>& names,
               const std::vector<std::span<const double>>& columns);

/// The header row of write_csv ("t,x,u\n").
std::string csv_header(const std::vector<std::string>& names);
/// Room write_csv_rows needs for `rows` rows of `channels` numbers.
constexpr std::size_t csv_rows_room(std::size_t rows, std::size_t channels) noexcept {
  return rows * (channels == 0 ? 1 : channels * (kMaxNumberChars + 1));
}
/// Writes rows [begin, end) of `columns` as write_csv does at `p` (csv_rows_room of room) and
/// returns the end of the text.
char* write_csv_rows(char* p, const std::vector<std::span<const double>>& columns, std::size_t begin, std::size_t end,
                     NumberTexts& texts);

/// Shortest round-trip text of a double ("nan"/"inf" spelled out).
std::string format_double(double v);

}  // namespace pealab::json

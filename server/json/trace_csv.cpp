#include "json/trace_csv.hpp"

#include <algorithm>
#include <charconv>

namespace pealab::json {

std::string format_double(double v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

std::string csv_header(const std::vector<std::string>& names) {
  std::string s;
  for (std::size_t i = 0; i < names.size(); ++i) (s += i ? "," : "") += names[i];
  s.push_back('\n');
  return s;
}

char* write_csv_rows(char* p, const std::vector<std::span<const double>>& columns, std::size_t begin, std::size_t end,
                     NumberTexts& texts) {
  for (std::size_t r = begin; r < end; ++r) {
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (i) *p++ = ',';
      p = texts.write(p, columns[i][r]);
    }
    *p++ = '\n';
  }
  return p;
}

void write_csv(std::ostream& os, const std::vector<std::string>& names,
               const std::vector<std::span<const double>>& columns) {
  os << csv_header(names);
  std::size_t n = columns.empty() ? 0 : columns[0].size();
  for (const auto& c : columns) n = std::min(n, c.size());
  constexpr std::size_t kRows = 1024;  // rows per write
  std::string buf(csv_rows_room(kRows, columns.size()), '\0');
  NumberTexts texts;
  for (std::size_t r = 0; r < n; r += kRows) {
    const char* e = write_csv_rows(buf.data(), columns, r, std::min(n, r + kRows), texts);
    os.write(buf.data(), e - buf.data());
  }
}

}  // namespace pealab::json

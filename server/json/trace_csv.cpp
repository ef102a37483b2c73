#include "json/trace_csv.hpp"

#include <charconv>

namespace pealab::json {

std::string format_double(double v) {
  char buf[32];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

void write_csv(std::ostream& os, const std::vector<std::string>& names,
               const std::vector<std::span<const double>>& columns) {
  for (std::size_t i = 0; i < names.size(); ++i) os << (i ? "," : "") << names[i];
  os << '\n';
  std::size_t n = columns.empty() ? 0 : columns[0].size();
  for (const auto& c : columns) n = std::min(n, c.size());
  char buf[32];
  std::string line;
  for (std::size_t r = 0; r < n; ++r) {
    line.clear();
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (i) line.push_back(',');
      auto res = std::to_chars(buf, buf + sizeof buf, columns[i][r]);
      line.append(buf, res.ptr);
    }
    line.push_back('\n');
    os << line;
  }
}

}  // namespace pealab::json

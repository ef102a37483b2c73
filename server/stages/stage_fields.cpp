#include "stages/stage_fields.hpp"

#include <algorithm>
#include <cmath>

#include "json/experiment_json.hpp"

namespace pealab::stages::fields {

using nlohmann::json;
using pealab::json::ConfigError;

const json& member(const json& j, std::string_view key) {
  static const json kNull;
  auto it = j.find(key);
  return it == j.end() ? kNull : *it;
}

double number(const json& j, const std::string& path, std::string_view key, double def, double lo, double hi,
              std::string_view unit, bool required) {
  const std::string p = join_path(path, key);
  const std::string range = "[" + num(lo) + ", " + num(hi) + "]" + (unit.empty() ? "" : " " + std::string(unit));
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) throw ConfigError(p, "required (a number in " + range + ")");
    return def;
  }
  if (!it->is_number()) throw ConfigError(p, "expected a number in " + range + ", got " + show(*it));
  const double x = it->get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) throw ConfigError(p, show(*it) + " is out of range; allowed " + range);
  return x;
}

std::int64_t integer(const json& j, const std::string& path, std::string_view key, std::int64_t def, std::int64_t lo,
                     std::int64_t hi, bool required) {
  const std::string p = join_path(path, key);
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) throw ConfigError(p, "required (an integer in " + range + ")");
    return def;
  }
  if (!it->is_number_integer() || it->get<double>() < static_cast<double>(lo) || it->get<double>() > static_cast<double>(hi))
    throw ConfigError(p, "expected an integer in " + range + ", got " + show(*it));
  return it->get<std::int64_t>();
}

std::string text(const json& j, const std::string& path, std::string_view key, std::string def, std::size_t max_len,
                 bool required) {
  const std::string p = join_path(path, key);
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) throw ConfigError(p, "required (a string)");
    return def;
  }
  if (!it->is_string()) throw ConfigError(p, "expected a string, got " + show(*it));
  std::string s = it->get<std::string>();
  if (s.size() > max_len) throw ConfigError(p, "longer than " + std::to_string(max_len) + " characters");
  if (s.find('\0') != std::string::npos) throw ConfigError(p, "contains a NUL character");
  return s;
}

}  // namespace pealab::stages::fields

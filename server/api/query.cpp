#include "api/query.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>

#include "api/errors.hpp"
#include "api/trace_table.hpp"

namespace pealab::api {

using http::Request;

const std::string* query_value(const Request& req, const std::string& key) {
  auto it = req.query.find(key);
  return it == req.query.end() ? nullptr : &it->second;
}

std::optional<std::int64_t> query_int(const Request& req, const std::string& key, std::int64_t lo, std::int64_t hi) {
  const std::string* v = query_value(req, key);
  if (!v || v->empty()) return std::nullopt;
  std::int64_t x = 0;
  const auto res = std::from_chars(v->data(), v->data() + v->size(), x);
  if (res.ec != std::errc() || res.ptr != v->data() + v->size() || x < lo || x > hi)
    throw ApiError(400, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + *v + "'",
                   key);
  return x;
}

std::optional<double> query_number(const Request& req, const std::string& key) {
  const std::string* v = query_value(req, key);
  if (!v || v->empty()) return std::nullopt;
  double x = 0;
  const auto res = std::from_chars(v->data(), v->data() + v->size(), x);
  if (res.ec != std::errc() || res.ptr != v->data() + v->size() || !std::isfinite(x))
    throw ApiError(400, "expected a finite number (s), got '" + *v + "'", key);
  return x;
}

// api.md: a window with from > to is a 400 naming `to`.
void check_window(std::optional<double> from, std::optional<double> to) {
  if (from && to && *from > *to) {
    std::string a, b;
    append_json_number(a, *from);
    append_json_number(b, *to);
    throw ApiError(400, "empty window: to (" + b + " s) is before from (" + a + " s)", "to");
  }
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= s.size()) {
    const auto j = std::min(s.find(',', i), s.size());
    std::string item = s.substr(i, j - i);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (!item.empty()) out.push_back(item);
    i = j + 1;
  }
  return out;
}

// Channels named by ?channels= (else `fallback`, else all), "t" first and once. Unknown names
// are a 400, unless `skip_missing` (compare: runs of different controllers record different
// internals).
std::vector<std::string> pick_channels(const Request& req, const std::vector<std::string>& available,
                                       const std::vector<std::string>& fallback, bool skip_missing) {
  std::vector<std::string> asked;
  if (const std::string* v = query_value(req, "channels"); v && !v->empty()) asked = split_list(*v);
  else if (!fallback.empty()) asked = fallback;
  else asked = available;
  std::vector<std::string> out{"t"};
  for (const auto& c : asked) {
    if (c == "t" || std::find(out.begin(), out.end(), c) != out.end()) continue;
    if (std::find(available.begin(), available.end(), c) == available.end()) {
      if (skip_missing) continue;
      std::string list;
      for (const auto& a : available) list += (list.empty() ? "" : ", ") + a;
      throw ApiError(400, "unknown channel '" + c + "' (this run records: " + list + ")", "channels");
    }
    out.push_back(c);
  }
  return out;
}

}  // namespace pealab::api

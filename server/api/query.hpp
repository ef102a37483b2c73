#pragma once
// Query-string parameters as the routes read them: each bad value is a 400 naming the parameter.
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "http/message.hpp"

namespace pealab::api {

/// The raw value of ?key= (null when absent).
const std::string* query_value(const http::Request& req, const std::string& key);
/// An integer in [lo, hi] (nullopt when absent or empty).
std::optional<std::int64_t> query_int(const http::Request& req, const std::string& key, std::int64_t lo,
                                      std::int64_t hi);
/// A finite number in seconds (nullopt when absent or empty).
std::optional<double> query_number(const http::Request& req, const std::string& key);
/// A window with from > to is a 400 naming `to`.
void check_window(std::optional<double> from, std::optional<double> to);
/// "a, b,,c" -> {"a", "b", "c"}.
std::vector<std::string> split_list(const std::string& s);
/// Channels named by ?channels= (else `fallback`, else all), "t" first and once. Unknown names
/// are a 400, unless `skip_missing` (compare: runs of different controllers record different
/// internals).
std::vector<std::string> pick_channels(const http::Request& req, const std::vector<std::string>& available,
                                       const std::vector<std::string>& fallback = {}, bool skip_missing = false);

}  // namespace pealab::api

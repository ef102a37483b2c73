#pragma once
// Parses a request body as JSON and, when it is not valid JSON, says where: the JSON path of the
// value being read when the syntax broke ("duration" for {"duration": NaN}), so a body written by
// a script that emits NaN or Infinity gets a 400 naming the field, like any other bad value.
#include <nlohmann/json.hpp>
#include <string_view>

#include "json/experiment_json.hpp"

namespace pealab::json {

/// Deepest nesting of objects and arrays a body may have.
inline constexpr std::size_t kMaxJsonDepth = 64;

/// Throws ConfigError(path, "invalid JSON at byte N: ...") on a syntax error, on nesting deeper
/// than kMaxJsonDepth, and on a key given twice in one object (the path names that key).
nlohmann::json parse_body(std::string_view text);

}  // namespace pealab::json

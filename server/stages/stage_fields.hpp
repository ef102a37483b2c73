#pragma once
// Reading the stages file's fields: each checked once, the error naming its full path
// ("stages[0].safety.u_max") and the allowed range. Shared by the stages-file parser and the
// backends' field tables (stage_backend.hpp); errors are json::ConfigError.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

#include "common/number_text.hpp"
#include "json/fields.hpp"

namespace pealab::stages::fields {

// The JSON edge's helpers (json/fields.hpp), so a stages-file error reads as any other.
using pealab::json::check_keys;
using pealab::json::join_path;
using pealab::json::require_object;
using pealab::json::show;
using pealab::num;

/// `j[key]`, or JSON null when absent.
const nlohmann::json& member(const nlohmann::json& j, std::string_view key);

/// A finite number in [lo, hi] (`def` when absent or null, unless `required`).
double number(const nlohmann::json& j, const std::string& path, std::string_view key, double def, double lo,
              double hi, std::string_view unit, bool required = false);
/// An integer in [lo, hi].
std::int64_t integer(const nlohmann::json& j, const std::string& path, std::string_view key, std::int64_t def,
                     std::int64_t lo, std::int64_t hi, bool required = false);
/// A string of at most `max_len` characters without NUL.
std::string text(const nlohmann::json& j, const std::string& path, std::string_view key, std::string def,
                 std::size_t max_len, bool required = false);

}  // namespace pealab::stages::fields

#pragma once
// Reading the stages file's fields: each checked once, the error naming its full path
// ("stages[0].safety.u_max") and the allowed range. Shared by the stages-file parser and the
// backends' field tables (stage_backend.hpp); errors are json::ConfigError.
#include <cstdint>
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>

namespace pealab::stages::fields {

/// "a.b" ("b" when `path` is empty).
std::string join(const std::string& path, std::string_view key);
/// A short rendering of a JSON value for an error message.
std::string show(const nlohmann::json& v);
/// A number as an error message spells it (up to 10 significant digits).
std::string num(double v);

void require_object(const nlohmann::json& j, const std::string& path);
/// Every key of `j` must be in `allowed`; `why` is appended to the error (e.g. " for backend \"udp\"").
void check_keys(const nlohmann::json& j, const std::string& path, std::span<const std::string_view> allowed,
                const std::string& why = "");
void check_keys(const nlohmann::json& j, const std::string& path, std::initializer_list<std::string_view> allowed,
                const std::string& why = "");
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

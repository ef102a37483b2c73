#pragma once
// What every JSON reader of the server shares, so an error reads the same wherever it is raised:
// the path of a nested field, how a value is shown in a message, and the checks that a value is an
// object and has no field it does not know (a typo must not silently fall back to a default).
#include <initializer_list>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>

#include "common/number_text.hpp"

namespace pealab::json {

/// "backend.plant" + "m" -> "backend.plant.m"; "" + "m" -> "m".
std::string join_path(const std::string& path, std::string_view key);
/// A value as an error message shows it: "an object", "an array of N", or its JSON (at most 60
/// characters): never a whole user document.
std::string show(const nlohmann::json& v);
/// Throws ConfigError(path, "control character 0x1b at offset N is not allowed (printable text
/// only)") for the first C0 control character or DEL in `s`: stored names end up in SQLite, logs,
/// CSV headers and the dashboard, where NUL cuts them short and ESC or CR forge lines.
void require_printable(std::string_view s, const std::string& path);
/// Throws ConfigError(path, "expected an object, got ...") unless `j` is an object.
void require_object(const nlohmann::json& j, const std::string& path);
/// Throws ConfigError(path.key, "unknown field (allowed: a, b, c)" + why) for the first key of
/// `j` not in `allowed`.
void check_keys(const nlohmann::json& j, const std::string& path, std::initializer_list<std::string_view> allowed,
                const std::string& why = "");
/// The same for a list made at run time (a stage backend's field table).
void check_keys(const nlohmann::json& j, const std::string& path, std::span<const std::string_view> allowed,
                const std::string& why = "");

}  // namespace pealab::json

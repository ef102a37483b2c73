#include "json/fields.hpp"

#include <algorithm>
#include <cstdio>

#include "json/experiment_json.hpp"

namespace pealab::json {

std::string join_path(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string show(const nlohmann::json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array of " + std::to_string(v.size());
  std::string s = v.dump();
  if (s.size() > 60) s = s.substr(0, 57) + "...";
  return s;
}

void require_printable(std::string_view s, const std::string& path) {
  for (std::size_t i = 0; i < s.size(); ++i) {
    const auto c = static_cast<unsigned char>(s[i]);
    if (c < 0x20 || c == 0x7f) {
      char hex[8];
      std::snprintf(hex, sizeof hex, "0x%02x", c);
      throw ConfigError(path, std::string("control character ") + hex + " at offset " + std::to_string(i) +
                                  " is not allowed (printable text only)");
    }
  }
}

void require_object(const nlohmann::json& j, const std::string& path) {
  if (!j.is_object()) throw ConfigError(path, "expected an object, got " + show(j));
}

void check_keys(const nlohmann::json& j, const std::string& path, std::span<const std::string_view> allowed,
                const std::string& why) {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    std::string list;
    for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    throw ConfigError(join_path(path, it.key()), "unknown field (allowed: " + list + ")" + why);
  }
}

void check_keys(const nlohmann::json& j, const std::string& path, std::initializer_list<std::string_view> allowed,
                const std::string& why) {
  check_keys(j, path, std::span<const std::string_view>(allowed.begin(), allowed.size()), why);
}

}  // namespace pealab::json

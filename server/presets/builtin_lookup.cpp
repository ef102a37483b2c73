#include "presets/builtin_lookup.hpp"

#include "presets/presets.hpp"

namespace pealab::presets {

json::PresetLookup builtin_lookup() {
  return [](const std::string& name, const std::string& type) -> std::optional<nlohmann::json> {
    const nlohmann::json all = presets_json(type);
    if (auto it = all.find(name); it != all.end()) return *it;
    return std::nullopt;
  };
}

}  // namespace pealab::presets

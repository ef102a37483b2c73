#include "presets/presets.hpp"

#include <map>
#include <stdexcept>
#include <string>

#include "control/controller.hpp"
#include "json/experiment_json.hpp"

namespace pealab::presets {

// Generated at configure time from presets/tuned/*.json (tuned_presets.cpp.in).
namespace generated {
struct Entry {
  const char* type;
  const char* json;
};
extern const Entry kTuned[];
extern const std::size_t kTunedCount;
}  // namespace generated

namespace {
const std::map<std::string, nlohmann::json, std::less<>>& documents() {
  static const auto docs = [] {
    std::map<std::string, nlohmann::json, std::less<>> m;
    for (std::size_t i = 0; i < generated::kTunedCount; ++i)
      m.emplace(generated::kTuned[i].type, nlohmann::json::parse(generated::kTuned[i].json));
    return m;
  }();
  return docs;
}
}  // namespace

const nlohmann::json* tuned_document(std::string_view type) {
  const auto& d = documents();
  auto it = d.find(type);
  return it == d.end() ? nullptr : &it->second;
}

std::optional<nlohmann::json> tuned(std::string_view type) {
  const auto* doc = tuned_document(type);
  if (!doc || !doc->contains("params")) return std::nullopt;
  return doc->at("params");
}

std::optional<std::vector<double>> tuned_params(std::string_view type) {
  const ControllerInfo* info = find_controller(type);
  const auto p = tuned(type);
  if (!info || !p) return std::nullopt;
  return json::parse_params(*p, info->schema, default_params(*info), "presets.tuned." + std::string(type));
}

nlohmann::json paper(std::string_view type) {
  nlohmann::json o = nlohmann::json::object();
  if (const ControllerInfo* info = find_controller(type))
    for (const auto& s : info->schema) o[std::string(s.name)] = s.default_value;
  return o;
}

nlohmann::json presets_json(std::string_view type) {
  nlohmann::json o = {{"paper", paper(type)}};
  if (const ControllerInfo* info = find_controller(type))  // declared by the controller itself
    for (const auto& p : info->presets) {
      nlohmann::json v = paper(type);
      for (const auto& pv : p.values) v[std::string(pv.name)] = pv.value;
      o[std::string(p.name)] = std::move(v);
    }
  if (auto t = tuned(type)) o["tuned"] = *t;
  return o;
}

TunedParamsLookup tuned_lookup() {
  return [](std::string_view type) { return tuned_params(type); };
}

}  // namespace pealab::presets

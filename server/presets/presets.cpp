#include "presets/presets.hpp"

#include <map>
#include <tuple>
#include <stdexcept>
#include <string>
#include <utility>

#include "control/controller.hpp"
#include "json/experiment_json.hpp"

namespace pealab::presets {

// Generated at configure time from presets/tuned/**/*.json (tuned_presets.cpp.in).
namespace generated {
struct Entry {
  const char* path;
  const char* json;
};
extern const Entry kTuned[];
extern const std::size_t kTunedCount;
}  // namespace generated

namespace {
using Key = std::tuple<std::string, std::string, bool>;  // (type, stage, feedforward)

bool doc_feedforward(const nlohmann::json& doc) {
  const auto& p = doc.value("params", nlohmann::json::object());
  return p.contains("feedforward") && p["feedforward"].is_number() && p["feedforward"].get<double>() > 0.0;
}

const std::map<Key, nlohmann::json, std::less<>>& documents() {
  static const auto docs = [] {
    std::map<Key, nlohmann::json, std::less<>> m;
    for (std::size_t i = 0; i < generated::kTunedCount; ++i) {
      auto doc = nlohmann::json::parse(generated::kTuned[i].json);
      const std::string where = std::string("server/presets/") + generated::kTuned[i].path;
      if (!doc.is_object() || !doc.contains("type") || !doc["type"].is_string())
        throw std::logic_error(where + ": no \"type\"");
      std::string stage = "nominal";
      if (doc.contains("tuning") && doc["tuning"].contains("stage")) stage = doc["tuning"]["stage"].get<std::string>();
      const bool ff = doc_feedforward(doc);
      if (!m.emplace(Key{doc["type"].get<std::string>(), stage, ff}, std::move(doc)).second)
        throw std::logic_error(where + ": a second preset for the same type, stage and feedforward");
    }
    return m;
  }();
  return docs;
}
}  // namespace

const nlohmann::json* tuned_document(std::string_view type, std::string_view stage, bool feedforward) {
  const auto& d = documents();
  auto it = d.find(Key{std::string(type), std::string(stage), feedforward});
  return it == d.end() ? nullptr : &it->second;
}

std::optional<nlohmann::json> tuned(std::string_view type, std::string_view stage, bool feedforward) {
  const auto* doc = tuned_document(type, stage, feedforward);
  if (!doc || !doc->contains("params")) return std::nullopt;
  return doc->at("params");
}

std::optional<std::vector<double>> tuned_params(std::string_view type, std::string_view stage, bool feedforward) {
  const ControllerInfo* info = find_controller(type);
  const auto p = tuned(type, stage, feedforward);
  if (!info || !p) return std::nullopt;
  return json::parse_params(*p, info->schema, default_params(*info),
                            "presets." + std::string(stage) + "." + std::string(type) + (feedforward ? "_ff" : ""));
}

bool has_gain_set(Gains g) {
  const auto stage = gain_set(g).stage;
  if (stage.empty()) return true;
  for (auto c : suite_controllers())
    if (!tuned_params(c, stage)) return false;
  return true;
}

std::optional<std::vector<Gains>> gain_choice(std::string_view name, std::vector<std::string>* left_out) {
  if (name == "both") return std::vector<Gains>{Gains::kPaper, Gains::kTuned};
  if (name == "all") {
    std::vector<Gains> v;
    for (const auto& g : gain_sets()) {
      if (has_gain_set(g.gains)) v.push_back(g.gains);
      else if (left_out) left_out->emplace_back(g.id);
    }
    return v;
  }
  if (auto g = parse_gains(name)) return std::vector<Gains>{*g};
  return std::nullopt;
}

std::vector<std::string> gain_choices() {
  std::vector<std::string> v;
  for (const auto& g : gain_sets()) v.emplace_back(g.id);
  v.emplace_back("both");
  v.emplace_back("all");
  return v;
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
  for (const auto& g : gain_sets())
    if (!g.stage.empty())
      for (bool ff : {false, true})
        if (auto t = tuned(type, g.stage, ff)) o[std::string(g.id) + (ff ? "_ff" : "")] = *t;
  return o;
}

TunedParamsLookup tuned_lookup() {
  return [](std::string_view type, std::string_view stage, bool ff) { return tuned_params(type, stage, ff); };
}

nlohmann::json tuning_json(std::span<const Gains> gains) {
  nlohmann::json out = nlohmann::json::object();
  for (Gains g : gains) {
    const auto& set = gain_set(g);
    if (set.stage.empty()) continue;
    nlohmann::json per = nlohmann::json::object();
    for (const auto& [key, doc] : documents()) {
      const auto& [type, stage, ff] = key;
      if (stage != set.stage) continue;
      const auto& t = doc.value("tuning", nlohmann::json::object());
      nlohmann::json o = {{"stage", stage}, {"feedforward", ff}};
      for (const char* k : {"budget", "seed", "cost", "paper_cost", "tuned", "fixed", "max_ms_db", "step_emax_weight", "objective",
                            "retuned", "derived_from"})
        if (t.contains(k)) o[k] = t[k];
      for (const char* k : {"margins", "objectives", "convergence"})
        if (doc.contains(k)) o[k] = doc[k];
      per[type + (ff ? "_ff" : "")] = std::move(o);
    }
    out[std::string(set.id)] = std::move(per);
  }
  return out;
}

}  // namespace pealab::presets

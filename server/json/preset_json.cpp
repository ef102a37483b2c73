#include "json/preset_json.hpp"

#include "json/experiment_json.hpp"
#include "json/fields.hpp"

namespace pealab::json {

std::string resolve_preset(nlohmann::json& body, const PresetLookup& lookup) {
  if (!body.is_object()) return "";
  auto c = body.find("controller");
  if (c == body.end() || !c->is_object()) return "";
  auto p = c->find("preset");
  if (p == c->end()) return "";
  if (p->is_null()) {
    c->erase(p);
    return "";
  }
  if (!p->is_string() || p->get<std::string>().empty() || p->get<std::string>().size() > 80)
    throw ConfigError("controller.preset", "expected the name of a gain preset (1 to 80 characters), got " + p->dump());
  const std::string name = *p;
  // The type names whose presets: a type that is not a string is refused here as the parser
  // would refuse it (null or absent: the parser's default).
  const auto t = c->find("type");
  if (t != c->end() && !t->is_null() && !t->is_string())
    throw ConfigError("controller.type", "expected a string, got " + show(*t));
  const std::string type = t != c->end() && t->is_string() ? t->get<std::string>() : std::string("open_loop");
  const auto params = lookup ? lookup(name, type) : std::nullopt;
  if (!params)
    throw ConfigError("controller.preset",
                      "no gain preset '" + name + "' for controller " + type +
                          (lookup ? " (GET /api/gain-presets lists the saved ones; 'paper' and 'tuned' are built in)"
                                  : " (gain presets are not available here)"));
  nlohmann::json merged = params->is_object() ? *params : nlohmann::json::object();
  if (auto e = c->find("params"); e != c->end() && e->is_object())
    for (const auto& [k, v] : e->items()) merged[k] = v;  // explicit params override the preset's
  (*c)["params"] = merged;
  c->erase("preset");
  return name;
}

}  // namespace pealab::json

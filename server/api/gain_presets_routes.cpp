// Named gain presets: GET/POST /api/gain-presets, DELETE /api/gain-presets/{name}; a saved
// preset is used by name as `controller.preset`.
#include <algorithm>
#include <cctype>

#include "api/errors.hpp"
#include "api/routes.hpp"
#include "json/fields.hpp"
#include "control/controller.hpp"
#include "json/json_body.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

Json preset_json(const db::PresetRow& p) {
  return {{"name", p.name}, {"controller", p.controller}, {"params", Json::parse(p.params_json, nullptr, false)},
          {"created_at", p.created_at},
          {"tune_job", p.tune_job ? Json(*p.tune_job) : Json(nullptr)}};  // the tuning job that wrote it
}

Response list_gain_presets(const Deps& d) {
  Json out = Json::array();
  for (const auto& p : d.store.list_presets()) out.push_back(preset_json(p));
  return Response::json(200, out);
}

Response save_gain_preset(const Deps& d, const Request& req) {
  const Json body = json::parse_body(req.body);
  if (!body.is_object()) throw ApiError(400, "expected {\"name\", \"controller\", \"params\"}");
  for (const auto& [k, v] : body.items())
    if (k != "name" && k != "controller" && k != "params") throw ApiError(400, "unknown field (allowed: name, controller, params)", k);
  check_preset_name(body.value("name", Json()), "name");
  const Json type = body.value("controller", Json());
  const ControllerDescriptor* info = type.is_string() ? find_controller(type.get<std::string>()) : nullptr;
  if (!info) {
    std::string list;
    for (const auto& ci : controller_registry()) list += (list.empty() ? "" : ", ") + std::string(ci.type);
    throw ApiError(400, "unknown controller " + type.dump() + " (allowed: " + list + ")", "controller");
  }
  const Json params = body.value("params", Json::object());
  // Stored complete (every parameter of the schema): a preset means the same gains later, even
  // if the schema's defaults change.
  const auto values = json::parse_params(params, info->schema, default_params(*info), "params");
  Json full = Json::object();
  for (std::size_t i = 0; i < info->schema.size(); ++i) full[std::string(info->schema[i].name)] = values[i];
  const std::string name = body["name"];
  const bool existed = d.store.get_preset(name).has_value();
  d.store.save_preset(name, std::string(info->type), full.dump());
  auto r = Response::json(existed ? 200 : 201, preset_json(*d.store.get_preset(name)));
  r.headers.emplace_back("Location", "/api/gain-presets/" + name);
  return r;
}

Response delete_gain_preset(const Deps& d, const std::string& name) {
  if (!d.store.remove_preset(name)) throw ApiError(404, "no preset '" + name + "'");
  return no_content();
}

}  // namespace

// 1-80 characters of letters, digits, space and _ . + - (it becomes a URL path segment).
void check_preset_name(const Json& v, const std::string& field) {
  if (!v.is_string()) throw ApiError(400, "expected a name (1-80 characters: letters, digits, space, _ . + -)", field);
  const std::string s = v;
  const bool ok = !s.empty() && s.size() <= 80 && s.front() != ' ' && s.back() != ' ' &&
                  std::all_of(s.begin(), s.end(), [](unsigned char c) {
                    return std::isalnum(c) || c == ' ' || c == '_' || c == '.' || c == '+' || c == '-';
                  });
  // The name as JSON shows it: a NUL or ESC in it is escaped, never cuts or forges the message.
  if (!ok) throw ApiError(400, json::show(v) + " is not a preset name (1-80 characters: letters, digits, space, _ . + -)", field);
  if (s == "paper" || s == "tuned" || s == "defaults")
    throw ApiError(400, "'" + s + "' is a built-in preset name; choose another", field);
}

void add_gain_preset_routes(Routes& r, const Deps& d) {
  r.group("gain-presets", "named gain sets, used as controller.preset");
  r.schema("GainPreset", schema(R"json({
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "controller": {"type": "string"},
        "params": {"type": "object", "additionalProperties": {"type": "number"}},
        "created_at": {"type": "string"},
        "tune_job": {"type": "integer", "nullable": true, "description": "the tuning job whose result it is"}
      }
    })json"));
  r.add(Operation("GET", "/api/gain-presets", "listGainPresets", "saved gain presets, by name")
          .returns(200, "presets", schema(R"({"type": "array", "items": {"$ref": "#/components/schemas/GainPreset"}})")),
        sync([&d](const Request&, const http::PathParams&) { return list_gain_presets(d); }));
  r.add(Operation("POST", "/api/gain-presets", "saveGainPreset",
                  "save (or replace) a named gain preset; params are validated and stored complete")
          .takes(schema(R"json({
            "type": "object",
            "required": ["name", "controller"],
            "properties": {
              "name": {
                "type": "string",
                "description": "1-80 characters: letters, digits, space, _ . + -; not paper, tuned, defaults"
              },
              "controller": {"type": "string"},
              "params": {"type": "object", "additionalProperties": {"type": "number"}}
            }
          })json"))
          .returns(201, "saved", ref("GainPreset"))
          .returns(200, "replaced", ref("GainPreset"))
          .fails(400),
        sync([&d](const Request& q, const http::PathParams&) { return save_gain_preset(d, q); }));
  r.add(Operation("DELETE", "/api/gain-presets/{name}", "deleteGainPreset", "delete a saved gain preset")
          .path_param("name", schema(R"({"type": "string"})"), "")
          .returns(204, "deleted", nullptr, "")
          .fails(404),
        sync([&d](const Request&, const http::PathParams& p) { return delete_gain_preset(d, p.at("name")); }));
}

}  // namespace pealab::api

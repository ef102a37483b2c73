// GET /api/controllers, /api/plant and /api/presets: what a run may be made of, each from its
// one descriptor (the controller registry, the plant's schema, the paper's scenarios).
#include "api/errors.hpp"
#include "api/routes.hpp"
#include "control/controller.hpp"
#include "experiment/paper_scenarios.hpp"
#include "json/experiment_schema.hpp"
#include "plant/pea_stage.hpp"
#include "presets/presets.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

Response controllers() {
  Json out = Json::array();
  for (const auto& info : controller_registry()) {
    Json defaults = Json::object();
    for (const auto& s : info.schema) defaults[std::string(s.name)] = s.default_value;
    Json internals = Json::array();
    for (const auto& s : info.signals) internals.push_back(std::string(s.name));
    Json tuning = Json::array();
    for (const auto& d : info.tuning) tuning.push_back({{"name", d.name}, {"lo", d.lo}, {"hi", d.hi}, {"log", d.log}});
    Json plugin = nullptr;
    if (!info.plugin_file.empty()) plugin = {{"file", info.plugin_file}, {"sha256", info.plugin_sha256}};
    out.push_back({{"type", info.type}, {"label", info.label}, {"description", info.description},
                   {"params", json::to_json(info.schema)}, {"internals", internals},
                   {"signals", json::to_json(info.signals)}, {"defaults", defaults},
                   {"presets", presets::presets_json(info.type)}, {"tuning", tuning}, {"plugin", plugin}});
  }
  return Response::json(200, out);
}

Response plant() {
  Json defaults = Json::object();
  for (const auto& s : PeaStage::schema()) defaults[std::string(s.name)] = s.default_value;
  return Response::json(200, {{"params", json::to_json(PeaStage::schema())},
                              {"defaults", defaults},
                              {"variants", json::stage_variants_json()}});
}

Response scenarios() {
  Json out = Json::array();
  for (const auto& s : paper_scenarios())
    out.push_back({{"id", s.id}, {"title", s.title}, {"label", s.label}, {"experiment", json::to_json(s.config)}});
  return Response::json(200, out);
}

}  // namespace

void add_catalog_routes(Routes& r, const Deps&) {
  constexpr auto kInline = http::Lane::kInline;
  r.group("catalog", "what a run may be made of: controllers, the plant, the paper's scenarios");
  r.schema("ParamSpec", schema(R"json({
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "unit": {"type": "string"},
        "default": {"type": "number"},
        "min": {"type": "number"},
        "max": {"type": "number"},
        "help": {"type": "string"},
        "integer": {"type": "boolean", "description": "only whole numbers allowed"}
      }
    })json"));
  r.schema("SignalSpec", schema(R"json({
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "unit": {"type": "string"},
        "group": {"type": "string", "description": "live chart group key ('' = the more-channels picker)"},
        "help": {"type": "string"},
        "axis": {"type": "string", "enum": ["right"]}
      }
    })json"));
  r.add(Operation("GET", "/api/controllers", "listControllers",
                  "controller types, each from its one descriptor: parameter schema, signals, tuning space, defaults, "
                  "presets, plugin file")
          .returns(200, "controllers", schema(R"json({
            "type": "array",
            "items": {
              "type": "object",
              "properties": {
                "type": {"type": "string"},
                "label": {"type": "string"},
                "description": {"type": "string"},
                "params": {"type": "array", "items": {"$ref": "#/components/schemas/ParamSpec"}},
                "internals": {"type": "array", "items": {"type": "string"}},
                "defaults": {"type": "object", "additionalProperties": {"type": "number"}},
                "presets": {
                  "type": "object",
                  "additionalProperties": {"type": "object", "additionalProperties": {"type": "number"}}
                },
                "signals": {"type": "array", "items": {"$ref": "#/components/schemas/SignalSpec"}},
                "tuning": {
                  "type": "array",
                  "items": {
                    "type": "object",
                    "properties": {
                      "name": {"type": "string"},
                      "lo": {"type": "number"},
                      "hi": {"type": "number"},
                      "log": {"type": "boolean"}
                    }
                  }
                },
                "plugin": {
                  "type": "object",
                  "nullable": true,
                  "properties": {"file": {"type": "string"}, "sha256": {"type": "string"}}
                }
              }
            }
          })json"))
            .on(kInline),
        sync([](const Request&, const http::PathParams&) { return controllers(); }));
  r.add(Operation("GET", "/api/plant", "getPlant", "plant parameter schema and defaults, and the stage variants")
          .returns(200, "plant", schema(R"json({
            "type": "object",
            "properties": {
              "params": {"type": "array", "items": {"$ref": "#/components/schemas/ParamSpec"}},
              "defaults": {"type": "object", "additionalProperties": {"type": "number"}},
              "variants": {
                "type": "array",
                "description": "the stage variants of core/experiment/stage_variants (nominal, perturbed, realistic): the default simulated backend with the variant applied, canonical form",
                "items": {
                  "type": "object",
                  "properties": {"id": {"type": "string"}, "summary": {"type": "string"}, "backend": {"type": "object"}}
                }
              }
            }
          })json"))
            .on(kInline),
        sync([](const Request&, const http::PathParams&) { return plant(); }));
  r.add(Operation("GET", "/api/presets", "listScenarios", "the paper's scenarios as ready experiment JSON")
          .returns(200, "presets", schema(R"json({
            "type": "array",
            "items": {
              "type": "object",
              "properties": {
                "id": {"type": "string"},
                "title": {"type": "string"},
                "label": {"type": "string", "description": "a short name for menus and tables"},
                "experiment": {"$ref": "#/components/schemas/Experiment"}
              }
            }
          })json")).on(kInline),
        sync([](const Request&, const http::PathParams&) { return scenarios(); }));
}

}  // namespace pealab::api

// GET /api/stages, POST /api/estop and POST /api/estop/reset: the admin's stages (pealab serve
// --stages), the emergency stop and the release of its latch.
#include "api/errors.hpp"
#include "api/routes.hpp"
#include "json/json_body.hpp"
#include "stages/stage_backend.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

// POST /api/estop/reset: optional body {"stage": NAME}: one stage; without it every latched stage.
Response estop_reset(const Deps& d, const Request& req) {
  std::string stage;
  if (!req.body.empty()) {
    const Json body = json::parse_body(req.body);
    if (!body.is_object()) throw json::ConfigError("", "expected an object, e.g. {\"stage\": \"bench-1\"} (or no body)");
    for (auto it = body.begin(); it != body.end(); ++it)
      if (it.key() != "stage") throw json::ConfigError(it.key(), "unknown field (allowed: stage)");
    if (auto it = body.find("stage"); it != body.end() && !it->is_null()) {
      if (!it->is_string() || it->get<std::string>().empty())
        throw json::ConfigError("stage", "expected a stage name (a string)");
      stage = it->get<std::string>();
    }
  }
  auto [out, released] = d.runs.reset_estop(stage);
  // 409 when a stage asked for stays latched: its far side still reports a fault, or cannot say.
  return Response::json(released ? 200 : 409, out);
}

// The names of the stage backends built in (and any a test links in): the registry decides.
Json backend_names() {
  Json names = Json::array();
  for (const auto& b : stages::stage_backends()) names.push_back(std::string(b.name));
  return names;
}

}  // namespace

void add_stage_routes(Routes& r, const Deps& d) {
  r.group("stages", "the lab's real stages and the emergency stop");
  Json stage = schema(R"json({
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "backend": {"type": "string", "description": "one of the backends built in (StageBackend in GET /api/stages backends)"},
        "description": {"type": "string"},
        "calibration": {"type": "object"},
        "safety": {
          "type": "object",
          "properties": {
            "u_min": {"type": "number"},
            "u_max": {"type": "number"},
            "max_slew": {"type": "number"},
            "x_min": {"type": "number"},
            "x_max": {"type": "number"},
            "safe_u": {"type": "number"},
            "ramp_time": {"type": "number"},
            "max_lost": {"type": "number"},
            "min_dt": {"type": "number"}
          }
        },
        "measurable_range": {"type": "array", "items": {"type": "number"}, "minItems": 2, "maxItems": 2,
                             "description": "the positions (um) the ADC can report, from the calibration"},
        "link": {"type": "string", "enum": ["idle", "up", "lost"]},
        "last_contact": {"type": "string", "format": "date-time", "nullable": true},
        "run_id": {"type": "integer", "nullable": true},
        "estop": {
          "type": "object",
          "required": ["latched"],
          "properties": {
            "latched": {"type": "boolean"},
            "at": {"type": "string", "format": "date-time"},
            "reason": {"type": "string"},
            "source": {"type": "string"}
          }
        },
        "held": {"type": "string", "nullable": true,
                 "description": "why a supervisor holds the stage (a controller that did not return), or null"}
      }
    })json");
  stage["properties"]["backend"]["enum"] = backend_names();
  // Each backend's settings as the stages file spells them, from its field table.
  for (const auto& b : stages::stage_backends())
    for (const auto& f : b.fields) {
      Json& p = stage["properties"][std::string(f.name)];
      if (!p.is_null()) continue;  // a name two backends share: the first one's type
      using K = stages::SettingField::Kind;
      p = {{"type", f.kind == K::kString ? "string" : f.kind == K::kInteger ? "integer" : "number"},
           {"description", std::string(b.name) + ": " + std::string(f.help)}};
      if (!f.choices.empty()) p["enum"] = std::vector<std::string>(f.choices.begin(), f.choices.end());
      if (f.presence == stages::SettingField::Presence::kOptional) p["nullable"] = true;
    }
  r.schema("Stage", std::move(stage));
  Json backend = schema(R"json({
      "type": "object",
      "required": ["name", "settings"],
      "properties": {
        "name": {"type": "string"},
        "label": {"type": "string"},
        "description": {"type": "string"},
        "settings": {
          "type": "array",
          "items": {
            "type": "object",
            "required": ["name", "type", "required"],
            "properties": {
              "name": {"type": "string"},
              "type": {"type": "string", "enum": ["string", "integer", "number"]},
              "required": {"type": "boolean"},
              "unit": {"type": "string"},
              "minimum": {"type": "number"},
              "maximum": {"type": "number"},
              "max_length": {"type": "integer"},
              "default": {},
              "enum": {"type": "array", "items": {"type": "string"}},
              "help": {"type": "string"}
            }
          }
        }
      }
    })json");
  backend["properties"]["name"]["enum"] = backend_names();
  r.schema("StageBackend", std::move(backend));
  r.schema("Estop", schema(R"json({
      "type": "object",
      "properties": {
        "at": {"type": "string", "format": "date-time"},
        "source": {"type": "string"},
        "stages": {
          "type": "array",
          "items": {
            "type": "object",
            "properties": {
              "stage": {"type": "string"},
              "run_id": {"type": "integer", "nullable": true},
              "latched": {"type": "boolean"},
              "action": {"type": "string"},
              "confirmed": {"type": "boolean", "description": "the run's loop or the idle far side acknowledged safe_u"}
            }
          }
        }
      }
    })json"));
  r.schema("EstopReset", schema(R"json({
      "type": "object",
      "required": ["stages"],
      "properties": {
        "stages": {
          "type": "array",
          "items": {
            "type": "object",
            "required": ["stage", "released"],
            "properties": {
              "stage": {"type": "string"},
              "released": {"type": "boolean"},
              "reason": {"type": "string"}
            }
          }
        },
        "error": {"type": "string", "description": "which stages stay latched and why (409 only)"}
      }
    })json"));
  // Registry state is in memory; an e-stop may command idle stages over their links.
  r.add(Operation("GET", "/api/stages", "listStages",
                  "the admin's stages (pealab serve --stages): limits, calibration, link state, last contact, the run "
                  "holding each, its e-stop latch; the last 20 emergency stops; the stage backends built in and "
                  "their settings")
          .returns(200, "stages", schema(R"json({
            "type": "object",
            "required": ["stages", "estops"],
            "properties": {
              "stages": {"type": "array", "items": {"$ref": "#/components/schemas/Stage"}},
              "estops": {"type": "array", "items": {"$ref": "#/components/schemas/Estop"}},
              "backends": {"type": "array", "items": {"$ref": "#/components/schemas/StageBackend"}}
            }
          })json"))
            .on(http::Lane::kInline),
        sync([&d](const Request&, const http::PathParams&) {
          if (!d.runs.stages())
            return Response::json(200, {{"stages", Json::array()}, {"estops", Json::array()},
                                        {"backends", stages::stage_backends_json()}});
          return Response::json(200, d.runs.stages()->to_json());
        }));
  r.add(Operation("POST", "/api/estop", "emergencyStop",
                  "emergency stop: latches every stage (stored: it survives a restart); each stage run faults (reason "
                  "\"emergency stop\") and ramps to safe_u; idle stages get safe_u over their own link; runs created "
                  "before the answer are listed and faulted, later ones refused (409) until POST /api/estop/reset")
          .returns(200, "what was done per stage", ref("Estop")),
        sync([&d](const Request&, const http::PathParams&) {
          // Stage runs fault and ramp at their next sample; idle stages get safe_u; stored as events.
          return Response::json(200, d.runs.estop("POST /api/estop"));
        }));
  r.add(Operation("POST", "/api/estop/reset", "resetEmergencyStop",
                  "release the e-stop latch of one stage ({\"stage\": NAME}) or of every latched stage (no body): each "
                  "is re-armed at safe_u and released only when its far side answers and reports no fault")
          .takes(schema(R"json({
            "type": "object",
            "properties": {"stage": {"type": "string", "minLength": 1, "description": "one stage's name; absent: every latched stage"}},
            "additionalProperties": false
          })json"), false)
          .returns(200, "every stage asked for is released (or was not latched)", ref("EstopReset"))
          .fails(400, "an unknown stage or a bad body")
          .returns(409, "a stage stays latched: its far side still reports a fault, cannot confirm safe_u, or a run "
                        "still holds it (error says which)", ref("EstopReset")),
        sync([&d](const Request& q, const http::PathParams&) { return estop_reset(d, q); }));
}

}  // namespace pealab::api

#include "api/tune_routes.hpp"

#include <algorithm>
#include <cmath>

#include "api/errors.hpp"
#include "api/routes.hpp"
#include "control/controller.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/stage_variants.hpp"
#include "experiment/tuning.hpp"
#include "json/json_body.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

constexpr const char* kFields = "controller, budget, seed, scenarios, stage, name, max_ms_db, objective, fixed";

// The objective's default scenario ids (the four sines): the paper scenarios among the runs.
std::vector<std::string> default_scenarios(const std::string& type) {
  std::vector<std::string> ids;
  TuningTarget t;
  t.max_ms_db = INFINITY;
  for (const auto& cfg : tuning_runs(type, default_params(*find_controller(type)), t)) ids.push_back(cfg.scenario);
  return ids;
}

std::string join(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : ", ") + x;
  return s;
}

std::vector<std::string> tunable_controllers() {
  std::vector<std::string> out;
  for (const auto& d : controller_registry())
    if (!d.tuning.empty()) out.emplace_back(d.type);
  return out;
}

// An integer-valued JSON number in [lo, hi], else 400 "FIELD: V is out of range; allowed [lo, hi]".
std::int64_t integer_in(const Json& v, const char* field, std::int64_t lo, std::int64_t hi) {
  const std::string range = "[" + std::to_string(lo) + ", " + std::to_string(hi) + "]";
  if (!v.is_number() || std::floor(v.get<double>()) != v.get<double>())
    throw ApiError(400, std::string(field) + ": expected an integer in " + range + ", got " + v.dump(), field);
  const double x = v.get<double>();
  if (x < static_cast<double>(lo) || x > static_cast<double>(hi))
    throw ApiError(400, std::string(field) + ": " + v.dump() + " is out of range; allowed " + range, field);
  return static_cast<std::int64_t>(x);
}

// What a job may ask for, from the same lists parse_tune_request checks against (the Tune view
// builds its form from these).
Json tune_choices() {
  Json stages = Json::array();
  for (const auto& v : stage_variants()) stages.push_back({{"id", v.id}, {"summary", v.summary}});
  Json scenarios = Json::array();
  for (const auto& s : paper_scenarios()) scenarios.push_back({{"id", s.id}, {"title", s.title}, {"label", s.label}});
  Json defaults = Json::array();
  const auto tunable = tunable_controllers();
  if (!tunable.empty())
    for (const auto& id : default_scenarios(tunable.front())) defaults.push_back(id);
  return {{"controllers", tunable}, {"scenarios", scenarios}, {"default_scenarios", defaults}, {"stages", stages},
          {"default_stage", "nominal"}, {"default_max_ms_db", kDefaultMaxMsDb}};
}

}  // namespace

studies::TuneRequest parse_tune_request(const Json& body) {
  if (!body.is_object()) throw ApiError(400, "expected an object {" + std::string(kFields) + "}");
  for (const auto& [k, v] : body.items())
    if (k != "controller" && k != "budget" && k != "seed" && k != "scenarios" && k != "stage" && k != "name" &&
        k != "max_ms_db" && k != "objective" && k != "fixed")
      throw ApiError(400, k + ": unknown field (allowed: " + kFields + ")", k);
  studies::TuneRequest q;

  const auto tunable = tunable_controllers();
  const Json c = body.value("controller", Json());
  if (!c.is_string() || std::find(tunable.begin(), tunable.end(), c.get<std::string>()) == tunable.end())
    throw ApiError(400, "controller: " + c.dump() + " has no tuning space (allowed: " + join(tunable) + ")", "controller");
  q.controller = c.get<std::string>();

  if (!body.contains("budget"))
    throw ApiError(400, "budget: required (objective evaluations, an integer in [" + std::to_string(kMinTuneBudget) + ", " +
                            std::to_string(kMaxTuneBudget) + "])", "budget");
  q.budget = static_cast<int>(integer_in(body["budget"], "budget", kMinTuneBudget, kMaxTuneBudget));
  if (body.contains("seed")) q.seed = static_cast<std::uint64_t>(integer_in(body["seed"], "seed", 0, 4294967295LL));

  std::vector<std::string> ids;
  for (const auto& s : paper_scenarios()) ids.push_back(s.id);
  if (body.contains("scenarios")) {
    const Json& s = body["scenarios"];
    if (!s.is_array() || s.empty())
      throw ApiError(400, "scenarios: expected a non-empty array of paper scenario ids (allowed: " + join(ids) + ")", "scenarios");
    for (std::size_t i = 0; i < s.size(); ++i) {
      const std::string field = "scenarios[" + std::to_string(i) + "]";
      if (!s[i].is_string() || std::find(ids.begin(), ids.end(), s[i].get<std::string>()) == ids.end())
        throw ApiError(400, field + ": " + s[i].dump() + " is not a paper scenario (allowed: " + join(ids) + ")", field);
      if (std::find(q.scenarios.begin(), q.scenarios.end(), s[i].get<std::string>()) != q.scenarios.end())
        throw ApiError(400, field + ": " + s[i].dump() + " is listed twice", field);
      q.scenarios.push_back(s[i]);
    }
  } else {
    // The objective's default scenarios (tuning.hpp: the four sines), named so the job says what it ran.
    q.scenarios = default_scenarios(q.controller);
  }

  // Robustness: the Ms limit (dB; null = none).
  if (body.contains("max_ms_db")) {
    const Json& m = body["max_ms_db"];
    if (m.is_null()) q.max_ms_db = INFINITY;
    else if (!m.is_number() || !std::isfinite(m.get<double>()) || m.get<double>() < 0.0 || m.get<double>() > 100.0)
      throw ApiError(400, "max_ms_db: expected a number of dB in [0, 100] (or null: no limit), got " + m.dump(), "max_ms_db");
    else q.max_ms_db = m.get<double>();
  }
  if (body.contains("objective")) {
    const Json& o = body["objective"];
    if (!o.is_object()) throw ApiError(400, "objective: expected an object like {\"step_emax_weight\": 1}", "objective");
    for (const auto& [k, v] : o.items()) {
      if (k != "step_emax_weight") throw ApiError(400, "objective." + k + ": unknown field (allowed: step_emax_weight)", "objective." + k);
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0.0 || v.get<double>() > 100.0)
        throw ApiError(400, "objective.step_emax_weight: expected a number in [0, 100], got " + v.dump(),
                       "objective.step_emax_weight");
      q.step_emax_weight = v.get<double>();
    }
  }
  if (body.contains("fixed")) {
    const Json& f = body["fixed"];
    if (!f.is_object()) throw ApiError(400, "fixed: expected an object {\"name\": value} (e.g. {\"feedforward\": 0})", "fixed");
    for (const auto& [k, v] : f.items()) {
      if (!v.is_number()) throw ApiError(400, "fixed." + k + ": expected a number, got " + v.dump(), "fixed." + k);
      q.fixed.emplace_back(k, v.get<double>());
    }
    try {
      base_params(q.controller, q.target());
    } catch (const std::invalid_argument& e) {
      throw ApiError(400, std::string("fixed: ") + e.what(), "fixed");
    }
    if (searched_dims(q.controller, q.target()).empty())
      throw ApiError(400, "fixed: leaves nothing of " + q.controller + "'s tuning space to search", "fixed");
  }

  std::vector<std::string> stages;
  for (const auto& v : stage_variants()) stages.emplace_back(v.id);
  if (body.contains("stage")) {
    const Json& st = body["stage"];
    if (!st.is_string() || !find_stage_variant(st.get<std::string>()))
      throw ApiError(400, "stage: " + st.dump() + " is not a stage variant (allowed: " + join(stages) + ")", "stage");
    q.stage = st.get<std::string>();
  }

  if (body.contains("name")) {
    check_preset_name(body["name"], "name");
    q.preset = body["name"].get<std::string>();
  } else {
    q.preset = q.controller + " tuned";
  }
  return q;
}

void add_tune_routes(Routes& r, const Deps& d) {
  studies::TuneManager& m = *d.tune;
  r.group("tune", "tuning jobs: `pealab tune`'s search on the server, saved as a gain preset");
  r.schema("TuneJob", schema(R"json({
      "type": "object",
      "description": "a tuning job (api.md \"Tuning jobs\"); live progress while it runs, as stored (tune_jobs) once ended",
      "properties": {
        "id": {"type": "integer"},
        "controller": {"type": "string"},
        "budget": {"type": "integer"},
        "seed": {"type": "integer"},
        "scenarios": {"type": "array", "items": {"type": "string"}},
        "stage": {"type": "string"},
        "preset": {"type": "string", "description": "name of the gain preset the result is saved as"},
        "preset_saved": {
          "type": "boolean",
          "description": "true once the preset holds the result (completed, or cancelled after the first batch)"
        },
        "status": {"type": "string", "enum": ["queued", "running", "completed", "cancelled", "failed", "interrupted"]},
        "stop_requested": {"type": "boolean", "description": "while queued/running: a stop was asked for"},
        "progress": {
          "type": "object",
          "properties": {
            "evaluations": {"type": "integer"},
            "budget": {"type": "integer"},
            "best_cost": {"type": "number", "nullable": true}
          }
        },
        "paper_cost": {"type": "number", "description": "objective of the Table 1 gains (evaluation 1)", "nullable": true},
        "history": {
          "type": "array",
          "items": {"type": "number"},
          "description": "best objective after each evaluation (GET /api/tune/{id} only)"
        },
        "params": {
          "type": "object",
          "description": "the best gains {name: value} (complete schema) once ended",
          "nullable": true
        },
        "margins": {"type": "object", "nullable": true, "description": "the best gains' measured loop margins (ms_db ...)"},
        "max_ms_db": {"type": "number", "nullable": true, "description": "the Ms limit the search kept (dB; null: none)"},
        "objective": {"type": "object", "properties": {"step_emax_weight": {"type": "number"}}},
        "fixed": {"type": "object", "additionalProperties": {"type": "number"}},
        "error": {"type": "string", "nullable": true},
        "elapsed_s": {"type": "number"},
        "eta_s": {"type": "number"},
        "created_at": {"type": "string"},
        "started_at": {"type": "string", "nullable": true},
        "finished_at": {"type": "string", "nullable": true},
        "url": {"type": "string"}
      }
    })json"));
  r.add(Operation("POST", "/api/tune", "createTuneJob",
                  "start `pealab tune`'s search as a job on the worker pool (one job searches at a time, up to 4 "
                  "queued or running); the result is saved as the named gain preset")
          .takes(schema(R"json({
            "type": "object",
            "required": ["controller", "budget"],
            "additionalProperties": false,
            "properties": {
              "controller": {
                "type": "string",
                "description": "a controller type with a tuning space (GET /api/tune: choices.controllers)"
              },
              "budget": {
                "type": "integer",
                "minimum": 2,
                "maximum": 5000,
                "description": "objective evaluations (each runs every scenario)"
              },
              "seed": {"type": "integer", "minimum": 0, "maximum": 4294967295, "default": 1},
              "scenarios": {
                "type": "array",
                "minItems": 1,
                "items": {"type": "string"},
                "description": "paper scenario ids (GET /api/presets); default the four sines"
              },
              "stage": {
                "type": "string",
                "default": "nominal",
                "description": "stage variant id (GET /api/tune: choices.stages)"
              },
              "name": {
                "type": "string",
                "minLength": 1,
                "maxLength": 80,
                "description": "gain preset name (letters, digits, space, _ . + -); default \"CONTROLLER tuned\"; an existing preset of that name is replaced"
              },
              "max_ms_db": {
                "type": "number",
                "minimum": 0,
                "maximum": 100,
                "nullable": true,
                "default": 6,
                "description": "peak sensitivity limit (dB) each candidate must meet (measured by a probe); null: no limit"
              },
              "objective": {
                "type": "object",
                "additionalProperties": false,
                "properties": {
                  "step_emax_weight": {"type": "number", "minimum": 0, "maximum": 100, "description": "weight of the step's e_max in the objective"}
                }
              },
              "fixed": {
                "type": "object",
                "additionalProperties": {"type": "number"},
                "description": "parameters held at a value and not searched (e.g. {\"feedforward\": 1})"
              }
            }
          })json"))
          .returns(201, "queued or running", ref("TuneJob"))
          .fails(400)
          .fails(409),
        sync([&m](const Request& q, const http::PathParams&) {
          const studies::TuneRequest req = parse_tune_request(json::parse_body(q.body));
          std::int64_t id = 0;
          try {
            id = m.submit(req);
          } catch (const studies::TuneJobsFull& e) {
            throw ApiError(409, e.what());
          }
          Json j = m.get(id);
          auto res = Response::json(201, j);
          res.headers.emplace_back("Location", "/api/tune/" + std::to_string(id));
          return res;
        }));
  r.add(Operation("GET", "/api/tune", "listTuneJobs",
                  "the 100 newest tuning jobs (no history), the limits and the choices a job may ask for")
          .returns(200, "jobs", schema(R"json({
            "type": "object",
            "properties": {
              "jobs": {"type": "array", "items": {"$ref": "#/components/schemas/TuneJob"}},
              "limits": {
                "type": "object",
                "properties": {
                  "budget": {"type": "array", "items": {"type": "integer"}},
                  "max_running": {"type": "integer"},
                  "max_jobs": {"type": "integer"}
                }
              },
              "choices": {
                "type": "object",
                "properties": {
                  "controllers": {"type": "array", "items": {"type": "string"}},
                  "scenarios": {"type": "array", "items": {"type": "object"}},
                  "default_scenarios": {"type": "array", "items": {"type": "string"}},
                  "stages": {"type": "array", "items": {"type": "object"}},
                  "default_stage": {"type": "string"},
                  "default_max_ms_db": {"type": "number"}
                }
              }
            }
          })json")),
        sync([&m](const Request&, const http::PathParams&) {
          return Response::json(200, {{"jobs", m.list()},
                                      {"limits", {{"budget", {kMinTuneBudget, kMaxTuneBudget}},
                                                  {"max_running", m.options().max_running},
                                                  {"max_jobs", m.options().max_jobs}}},
                                      {"choices", tune_choices()}});
        }));
  r.add(Operation("GET", "/api/tune/{id}", "getTuneJob",
                  "a tuning job with its progress, convergence history, best gains and preset")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "tuning job id")
          .returns(200, "job", ref("TuneJob"))
          .fails(404),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "tuning job");
          Json j = m.get(id);
          if (j.is_null()) throw ApiError(404, "no tuning job " + std::to_string(id));
          return Response::json(200, j);
        }));
  r.add(Operation("POST", "/api/tune/{id}/stop", "stopTuneJob",
                  "cancel: a queued job ends cancelled at once (no preset); a running one stops after its current "
                  "batch and saves the best so far")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "tuning job id")
          .returns(200, "cancelled before it started: {id, status: cancelled, preset, preset_saved: false, message}", nullptr, "")
          .returns(202, "stopping: {id, status: running, stop_requested: true, preset, preset_saved: false, saves_preset: true, message}", nullptr, "")
          .fails(404)
          .fails(409),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "tuning job");
          const Json job = m.get(id);
          const std::string preset = job.is_null() ? "" : job.value("preset", "");
          switch (m.stop(id)) {
            case studies::TuneManager::StopOutcome::kNotFound: throw ApiError(404, "no tuning job " + std::to_string(id));
            case studies::TuneManager::StopOutcome::kAlreadyEnded:
              throw ApiError(409, "tuning job " + std::to_string(id) + " has already ended (" + job.value("status", "") +
                                      (job.value("preset_saved", false) ? "; its result is preset '" + preset + "'" : "; no preset was saved") + ")");
            case studies::TuneManager::StopOutcome::kCancelled:
              return Response::json(200, {{"id", id}, {"status", "cancelled"}, {"preset", preset}, {"preset_saved", false},
                                          {"message", "cancelled before it started: nothing was evaluated, no preset was saved"}});
            case studies::TuneManager::StopOutcome::kStopping: break;
          }
          return Response::json(202, {{"id", id}, {"status", "running"}, {"stop_requested", true}, {"preset", preset},
                                      {"preset_saved", false}, {"saves_preset", true},
                                      {"message", "the search stops after its current batch; the best so far is then saved as preset '" +
                                                      preset + "' (GET /api/tune/" + std::to_string(id) +
                                                      " says preset_saved once it is)"}});
        }));
}

}  // namespace pealab::api

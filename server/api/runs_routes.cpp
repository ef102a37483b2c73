// The /api/runs resource: queue a run (and check one without queuing it: POST /api/validate),
// list and read runs, delete, stop, tune a running run's parameters, page its events, and the
// WebSocket stream of one run (api/streams/run_stream).
#include <algorithm>
#include <set>

#include "api/errors.hpp"
#include "api/param_result.hpp"
#include "api/query.hpp"
#include "api/routes.hpp"
#include "api/run_meta.hpp"
#include "api/streams/run_stream.hpp"
#include "api/submission.hpp"
#include "experiment/config_warnings.hpp"
#include "json/experiment_schema.hpp"
#include "json/json_body.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

runs::Pace take_pace(Json& body) {
  auto it = body.find("pace");
  if (it == body.end() || it->is_null()) {
    if (it != body.end()) body.erase(it);
    return runs::Pace::kFast;
  }
  if (!it->is_string() || (*it != "fast" && *it != "realtime"))
    throw ApiError(400, "expected \"fast\" or \"realtime\", got " + it->dump(), "pace");
  const runs::Pace pace = *it == "realtime" ? runs::Pace::kRealtime : runs::Pace::kFast;
  body.erase(it);
  return pace;
}

const std::set<std::string> kStatuses{"queued",  "running",     "completed", "diverged",
                                      "stopped", "failed", "interrupted", "faulted"};

Response create_run(const Deps& d, const Request& req) {
  Json body = json::parse_body(req.body);
  if (!body.is_object()) throw ApiError(400, "expected an experiment object, got " + std::string(body.type_name()));
  const bool pace_given = body.contains("pace") && !body["pace"].is_null();
  runs::Pace pace = take_pace(body);
  // Preset resolved, scenario tag reconciled with the config, warnings collected (submission.cpp).
  const Submission sub = prepare_submission(std::move(body), d.parse_limits(), preset_lookup(d.store));
  const ExperimentConfig& cfg = sub.config;
  if (cfg.backend.type == "stage") {
    // A stage is driven in real time only: its loop is paced by the wall clock, sample by sample.
    if (pace_given && pace != runs::Pace::kRealtime)
      throw ApiError(400, "a run on a stage is always \"realtime\" (omit pace or say \"realtime\")", "pace");
    pace = runs::Pace::kRealtime;
  }
  if (pace == runs::Pace::kRealtime && cfg.settle + cfg.duration > d.options.max_realtime_s) {
    std::string a, b;
    append_json_number(a, cfg.settle + cfg.duration);
    append_json_number(b, d.options.max_realtime_s);
    throw ApiError(400, "a realtime run of settle + duration = " + a + " s would hold a worker for longer than the " + b +
                            " s allowed (pealab serve --max-realtime-s); shorten it or run it fast",
                   "duration");
  }
  std::int64_t id = 0;
  try {
    // Stored with the row, in its creating transaction: the warnings (a fast run cannot end
    // before them) and the provenance, the gain preset (and so the tuning job) the params came from.
    runs::SubmitNotes notes;
    for (const auto& w : sub.warnings) notes.warnings.push_back(w.dump());
    notes.preset = sub.preset;
    id = d.runs.submit(cfg, pace, std::move(notes));
  } catch (const runs::StageUnavailable& e) {  // busy, e-stopped or held
    auto r = Response::json(409, {{"error", e.what()}, {"field", "backend.name"}, {"stage", e.stage()},
                                  {"run_id", e.run_id() > 0 ? Json(e.run_id()) : Json(nullptr)}});
    return r;
  } catch (const runs::QueueFull& e) {
    auto r = Response::error(503, e.what());
    r.headers.emplace_back("Retry-After", "5");
    return r;
  }
  Json answer = {{"id", id}, {"status", "queued"}, {"scenario", sub.config.scenario}, {"warnings", sub.warnings}};
  if (!sub.preset.empty()) answer["preset"] = sub.preset;
  auto r = Response::json(201, answer);
  r.headers.emplace_back("Location", "/api/runs/" + std::to_string(id));
  return r;
}

Response list_runs(const Deps& d, const Request& req) {
  db::RunFilter f;
  if (auto v = query_value(req, "controller")) f.controller = *v;
  if (auto v = query_value(req, "status"); v && !v->empty()) {
    if (!kStatuses.count(*v))
      throw ApiError(400, "unknown status '" + *v + "' (allowed: queued, running, completed, diverged, stopped, failed, interrupted, faulted)",
                     "status");
    f.status = *v;
  }
  if (auto v = query_value(req, "scenario")) f.scenario = *v;
  if (auto v = query_value(req, "q")) f.q = *v;
  if (auto v = query_value(req, "sort"); v && !v->empty()) {
    const std::string key = (*v)[0] == '-' ? v->substr(1) : *v;
    if (!db::valid_sort_key(key))
      throw ApiError(400, "unknown sort '" + *v + "' (allowed: created_at, name, e_rms, e_rl, e_max; prefix - for descending)",
                     "sort");
    f.sort = *v;
  }
  if (auto v = query_int(req, "suite", 1, INT64_MAX)) f.suite_id = *v;
  add_run_filters(req, f);  // tag=, where=
  f.limit = query_int(req, "limit", 1, 500).value_or(50);
  f.offset = query_int(req, "offset", 0, INT64_MAX / 2).value_or(0);
  const auto page = d.store.list_runs(f);
  Json runs = Json::array();
  for (const auto& r : page.runs) runs.push_back(d.views.summary(r));
  return Response::json(200, {{"total", page.total}, {"runs", std::move(runs)}});
}

Response get_run(const Deps& d, std::int64_t id) {
  const auto row = d.store.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  return Response::json(200, d.views.detail(*row, true));
}

// Tags and a note, at any status (they describe the run, not its result).
Response patch_run(const Deps& d, std::int64_t id, const Request& req) {
  const RunMetaPatch p = parse_run_meta(json::parse_body(req.body));
  const auto row = d.store.update_run_meta(id, p.tags, p.note);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  return Response::json(200, d.views.detail(*row, true));
}

Response delete_run(const Deps& d, std::int64_t id) {
  // A queued/running row that no worker holds (its final state could not be stored, e.g. on a
  // full disk) is deleted too; a live one must be stopped first.
  const bool stale = !d.runs.find(id);
  switch (d.store.remove_run(id, stale)) {
    case db::RemoveResult::kRemoved: {
      Response r;
      r.status = 204;
      r.content_type.clear();
      return r;
    }
    case db::RemoveResult::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
    case db::RemoveResult::kActive:
      throw ApiError(409, "run " + std::to_string(id) + " is " + d.store.get_run(id)->status + ": stop it first");
  }
  throw ApiError(500, "unreachable");
}

Response stop_run(const Deps& d, std::int64_t id) {
  // `confirmed`: the run's runner saw the stop within a second (false: its controller does not return).
  const auto answer = d.runs.stop_and_wait(id, std::chrono::seconds(1));
  switch (answer.outcome) {
    case runs::RunManager::StopOutcome::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
    case runs::RunManager::StopOutcome::kAlreadyEnded: {
      // While its worker stores the rest the row may still say running: the run's own word first.
      const auto live = d.runs.find(id);
      const std::string status = live && !live->ended_as().empty() ? live->ended_as() : d.store.get_run(id)->status;
      throw ApiError(409, "run " + std::to_string(id) + " already ended (" + status + ")");
    }
    case runs::RunManager::StopOutcome::kStopping:
      return Response::json(202, {{"id", id}, {"status", "running"}, {"confirmed", answer.confirmed}});
    case runs::RunManager::StopOutcome::kStopped:
      return Response::json(202, {{"id", id}, {"status", "stopped"}, {"confirmed", true}});
  }
  throw ApiError(500, "unreachable");
}

void patch_params(const Deps& d, std::int64_t id, const Request& req, http::Respond respond) {
  Json body;
  try {
    body = json::parse_body(req.body);
  } catch (const json::ConfigError& e) {
    return respond(Response::error(400, e.what(), e.field()));
  }
  d.runs.set_params(id, body, [respond](runs::ParamResult r) { respond(Response::json(param_status(r), param_body(r))); });
}

Response events(const Deps& d, std::int64_t id, const Request& req) {
  if (!d.store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
  const std::int64_t after = query_int(req, "after", 0, INT64_MAX).value_or(0);
  const std::int64_t limit = query_int(req, "limit", 1, 1000).value_or(100);
  const auto page = d.store.events_after(id, after, limit);
  Json out = {{"id", id}, {"total", page.total}, {"dropped", page.dropped}, {"events", events_json(page)}};
  // The next page starts after the last event of this one; null when this one is the last.
  out["next_after"] = static_cast<std::int64_t>(page.events.size()) == limit ? Json(page.events.back().id) : Json(nullptr);
  return Response::json(200, out);
}

// A verdict, not a refusal: an invalid config is a 200 {"ok": false, "error", "field"} (the form
// asks on every edit; a browser would log each 400 as an error).
Response validate(const Deps& d, const Request& req) {
  const auto invalid = [](const std::string& error, const std::string& field) {
    Json j = {{"ok", false}, {"error", error}};
    if (!field.empty()) j["field"] = field;
    return Response::json(200, j);
  };
  try {
    Json body = json::parse_body(req.body);
    if (!body.is_object()) return invalid("expected an experiment object, got " + std::string(body.type_name()), "");
    (void)take_pace(body);  // checked as POST /api/runs checks it
    const Submission sub = prepare_submission(std::move(body), d.parse_limits(), preset_lookup(d.store));
    return Response::json(200, {{"ok", true},
                                {"scenario", sub.config.scenario},
                                {"warnings", sub.warnings},
                                {"experiment", json::to_json(sub.config)}});
  } catch (const json::ConfigError& e) {
    return invalid(e.what(), e.field());
  } catch (const ApiError& e) {
    if (e.status() != 400) throw;
    return invalid(e.what(), e.field());
  }
}

}  // namespace

void add_run_routes(Routes& r, const Deps& d) {
  const auto id_of = [](const http::PathParams& p) { return parse_id(p.at("id")); };
  r.group("runs", "experiments queued, running and stored");
  // The experiment and the body of POST /api/runs, from the field table and the registry.
  r.schema("Experiment", std::function<nlohmann::json()>([] { return json::experiment_openapi_schema(); }));
  r.schema("NewRun", std::function<nlohmann::json()>([] { return json::experiment_openapi_schema(true); }));
  r.schema("Status", {{"type", "string"},
                      {"enum", std::vector<std::string>(db::kRunStatuses.begin(), db::kRunStatuses.end())}});
  r.schema("RunSummary", schema(R"json({
      "type": "object",
      "properties": {
        "id": {"type": "integer"},
        "name": {"type": "string"},
        "scenario": {"type": "string"},
        "status": {"$ref": "#/components/schemas/Status"},
        "controller": {"type": "string"},
        "backend": {"type": "string"},
        "pace": {"type": "string", "enum": ["fast", "realtime"]},
        "created_at": {"type": "string", "format": "date-time"},
        "started_at": {"type": "string", "format": "date-time", "nullable": true},
        "finished_at": {"type": "string", "format": "date-time", "nullable": true},
        "progress": {"type": "number", "minimum": 0, "maximum": 1},
        "metrics": {"$ref": "#/components/schemas/Metrics"},
        "error": {"type": "string", "nullable": true},
        "version": {"type": "string"},
        "suite_id": {"type": "integer", "nullable": true},
        "stage": {"type": "string", "nullable": true, "description": "the stage a hardware run drove"},
        "reason": {
          "type": "string",
          "nullable": true,
          "description": "why the run faulted, stopped, diverged or failed (same text as error)"
        },
        "preset": {"type": "string", "nullable": true, "description": "the gain preset (controller.preset) the params came from"},
        "tune_job": {"type": "integer", "nullable": true, "description": "the tuning job that wrote that preset"},
        "tags": {"type": "array", "items": {"type": "string"}, "description": "the user's tags, alphabetical (PATCH /api/runs/{id})"},
        "note": {"type": "string", "description": "the user's note, \"\" when none (PATCH /api/runs/{id})"}
      }
    })json"));
  r.schema("RunDetail", schema(R"json({
      "allOf": [
        {"$ref": "#/components/schemas/RunSummary"},
        {
          "type": "object",
          "properties": {
            "config": {"$ref": "#/components/schemas/Experiment"},
            "channels": {"type": "array", "items": {"type": "string"}},
            "dt": {"type": "number"},
            "total_steps": {"type": "integer"},
            "samples": {"type": "integer"},
            "finals": {
              "type": "object",
              "nullable": true,
              "additionalProperties": {"type": "number", "nullable": true},
              "description": "the controller's final internal values (null: not a finite number)"
            },
            "events": {
              "type": "array",
              "items": {"$ref": "#/components/schemas/Event"},
              "description": "the latest events (at most 100), oldest first; all of them via /api/runs/{id}/events"
            },
            "events_total": {"type": "integer", "description": "stored events of the run"},
            "events_dropped": {
              "type": "integer",
              "description": "param/warning events not stored (beyond --max-events per run)"
            },
            "timing": {"type": "object", "allOf": [{"$ref": "#/components/schemas/Timing"}], "nullable": true},
            "plugin_file": {
              "type": "string",
              "nullable": true,
              "description": "controller plugin (.so) the run used; null for built-ins"
            },
            "plugin_sha256": {"type": "string", "nullable": true, "description": "hex SHA-256 of plugin_file"}
          }
        }
      ]
    })json"));
  r.schema("Metrics", schema(R"json({
      "type": "object",
      "nullable": true,
      "properties": {
        "e_rl": {"type": "number", "nullable": true},
        "e_rms": {"type": "number", "nullable": true},
        "e_max": {"type": "number", "nullable": true},
        "u_rms": {"type": "number", "nullable": true},
        "du_max": {"type": "number", "nullable": true},
        "stroke": {"type": "number", "nullable": true},
        "e_rms_true": {"type": "number", "nullable": true, "description": "um, RMS of x_true - xd over the same window (simulation only)"},
        "e_max_true": {"type": "number", "nullable": true},
        "e_rl_true": {"type": "number", "nullable": true},
        "e_max_run": {"type": "number", "nullable": true, "description": "um, largest |e| over the whole run after the settle"},
        "e_rms_transient": {"type": "number", "nullable": true, "description": "um, RMS of e over the first 0.2 s after the settle"},
        "settling_time": {"type": "number", "nullable": true, "description": "s, after which |e| stays under 2 x the window's e_max"},
        "samples": {"type": "integer"},
        "diagnostics": {"$ref": "#/components/schemas/Diagnostics"}
      }
    })json"));
  r.schema("Diagnostics", schema(R"json({
      "type": "object",
      "description": "Run diagnostics over the metrics window (core/experiment/run_diagnostics): share of samples at a DAC rail (within half an LSB of u_min/u_max), share of steps with |du| > chatter_threshold (10 % of the DAC span), share of measured x at an ADC range end. warnings: saturated (> 1 % at a rail), chattering (> 1 % chatter steps), adc_range (> 0.1 % at an ADC end).",
      "properties": {
        "samples": {"type": "integer"},
        "dac_rail_fraction": {"type": "number"},
        "chatter_fraction": {"type": "number"},
        "chatter_threshold": {"type": "number", "description": "V"},
        "du_max": {"type": "number", "description": "V"},
        "adc_range_fraction": {"type": "number"},
        "warnings": {"type": "array", "items": {"type": "string", "enum": ["saturated", "chattering", "adc_range"]}}
      }
    })json"));
  r.schema("Event", schema(R"json({
      "type": "object",
      "properties": {
        "id": {"type": "integer", "description": "event id, for paging (after=)"},
        "t": {"type": "number", "nullable": true},
        "kind": {"type": "string", "enum": ["param", "stop", "warning", "status", "estop"]},
        "payload": {"type": "object"},
        "created_at": {"type": "string", "format": "date-time"}
      }
    })json"));
  r.schema("Timing", schema(R"json({
      "type": "object",
      "description": "real-time figures of a stage run (web/docs/guides/real-stages.md); null for other runs. Live snapshots (WebSocket `timing` messages, GET while running) carry `live: true` and are read from the same histograms while the loop fills them",
      "properties": {
        "live": {"type": "boolean", "description": "true in a snapshot of a run still going"},
        "wake_latency_us": {"$ref": "#/components/schemas/Percentiles"},
        "exec_us": {"$ref": "#/components/schemas/Percentiles"},
        "round_trip_us": {"$ref": "#/components/schemas/Percentiles"},
        "overruns": {"type": "integer"},
        "lost": {"type": "integer"},
        "late": {"type": "integer"},
        "sent": {"type": "integer"},
        "received": {"type": "integer"},
        "samples": {"type": "integer"},
        "run_samples": {"type": "integer"},
        "period_us": {"type": "number"},
        "clamped": {"type": "integer"},
        "slewed": {"type": "integer"},
        "histogram": {
          "type": "object",
          "properties": {"bin_us": {"type": "number"}, "counts": {"type": "array", "items": {"type": "integer"}}}
        },
        "pre_roll": {"type": "integer", "description": "samples of the slew-limited ramp from safe_u to the run's first output (stored, roll -1)"},
        "post_roll": {"type": "integer", "description": "samples of the ramp back to safe_u after the run (stored, roll 1)"},
        "safe_confirmed": {"type": "boolean", "description": "the far side confirmed safe_u after the run"},
        "supervisor": {
          "type": "object",
          "description": "present when the supervisor took the stage over from a controller that did not return",
          "properties": {
            "took_over": {"type": "boolean"},
            "loop_released_link": {"type": "boolean"},
            "ramp_samples": {"type": "integer"}
          }
        },
        "setup_notes": {"type": "array", "items": {"type": "string"}},
        "ramp": {
          "type": "object",
          "properties": {"safe_u": {"type": "number"}, "ramp_time": {"type": "number"}, "u_final": {"type": "number"}}
        }
      },
      "required": ["lost"]
    })json"));
  r.schema("Percentiles", schema(R"json({
      "type": "object",
      "properties": {"p50": {"type": "number"}, "p99": {"type": "number"}, "max": {"type": "number"}},
      "required": ["p50", "p99", "max"]
    })json"));
  Json warning = schema(R"json({
      "type": "object",
      "description": "A warning about a valid experiment (POST /api/runs, POST /api/validate; stored with the run as a `warning` event with t = null).",
      "properties": {
        "code": {"type": "string"},
        "field": {"type": "string", "description": "the experiment JSON path at fault"},
        "message": {"type": "string"},
        "scenario": {"type": "string", "description": "scenario_*: the tag dropped or derived"}
      }
    })json");
  Json codes = Json::array();  // the codes as the submission and the core declare them
  for (auto c : kScenarioWarningCodes) codes.push_back(std::string(c));
  for (auto c : kConfigWarningCodes) codes.push_back(std::string(c));
  warning["properties"]["code"]["enum"] = std::move(codes);
  r.schema("Warning", std::move(warning));
  r.add(Operation("POST", "/api/runs", "createRun", "queue a run")
          .about("The cost of one run is bounded (GET /api/limits): samples x channels (max_values), samples x RK4 substeps (max_work, 400 naming duration or dt) and, for realtime runs, settle + duration (max_realtime_s, 400 naming duration).")
          .takes(ref("NewRun"))
          .returns(201, "queued", schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "status": {"type": "string", "enum": ["queued"]},
              "scenario": {
                "type": "string",
                "description": "the scenario tag as stored: a paper tag is kept only while the config is still that scenario; an untagged paper config gets its tag"
              },
              "warnings": {"type": "array", "items": {"$ref": "#/components/schemas/Warning"}},
              "preset": {"type": "string", "description": "the controller.preset the params came from"}
            }
          })json"))
          .fails(400)
          .fails(507)
          .fails(409, "the stage is held by another run (one run at a time per stage): {error, field: backend.name, stage, run_id}"),
        sync([&d](const Request& q, const http::PathParams&) { return create_run(d, q); }));
  r.add(Operation("GET", "/api/runs", "listRuns", "a page of run summaries")
          .param("controller", schema(R"({"type": "string"})"), "controller type")
          .param("status", ref("Status"), "run status")
          .param("scenario", schema(R"({"type": "string"})"), "scenario tag")
          .param("q", schema(R"({"type": "string"})"), "case-insensitive substring of the name")
          .param("suite", schema(R"({"type": "integer"})"), "runs of one suite")
          .param("tag", schema(R"({"type": "string"})"),
                 "runs carrying every one of these tags (comma-separated, at most " + std::to_string(db::kMaxFilterTags) + ")")
          .param("where", schema(R"({"type": "string"})"),
                 "conditions that must all hold, comma-separated (at most " + std::to_string(db::kMaxConditions) +
                     "): PATH OP VALUE with PATH metrics.NAME (also metrics.diagnostics.NAME), params.NAME or "
                     "config.PATH, OP one of < <= > >= = !=, VALUE a number (a text with = and !=); e.g. "
                     "metrics.e_rms<0.01,params.kp>=1")
          .param("limit", schema(R"({"type": "integer", "minimum": 1, "maximum": 500, "default": 50})"), "page size")
          .param("offset", schema(R"({"type": "integer", "minimum": 0, "default": 0})"), "rows to skip")
          .param("sort", schema(R"({"type": "string", "default": "-created_at"})"), "created_at, name, e_rms, e_rl or e_max; prefix - for descending")
          .returns(200, "page", schema(R"json({
            "type": "object",
            "properties": {
              "total": {"type": "integer"},
              "runs": {"type": "array", "items": {"$ref": "#/components/schemas/RunSummary"}}
            }
          })json"))
          .fails(400),
        sync([&d](const Request& q, const http::PathParams&) { return list_runs(d, q); }));
  r.add(Operation("GET", "/api/runs/{id}", "getRun", "run detail with config, channels and events")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .returns(200, "run", ref("RunDetail"))
          .fails(404),
        sync([&d, id_of](const Request&, const http::PathParams& p) { return get_run(d, id_of(p)); }));
  r.add(Operation("PATCH", "/api/runs/{id}", "updateRun",
                  "set a run's tags (replacing them) and/or its note, at any status; answers the run detail")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .takes({{"type", "object"},
                  {"additionalProperties", false},
                  {"minProperties", 1},
                  {"properties",
                   {{"tags",
                     {{"type", "array"},
                      {"maxItems", db::kMaxTags},
                      {"items", {{"type", "string"}, {"minLength", 1}, {"maxLength", db::kMaxTagLength},
                                 {"description", "printable, no comma"}}}}},
                    {"note", {{"type", "string"}, {"maxLength", db::kMaxNoteLength},
                              {"description", "text: no control character but newline and tab"}}}}}})
          .returns(200, "the run", ref("RunDetail"))
          .fails(400, "names tags, tags[i], note or the unknown field, with the allowed range")
          .fails(404),
        sync([&d, id_of](const Request& q, const http::PathParams& p) { return patch_run(d, id_of(p), q); }));
  r.add(Operation("DELETE", "/api/runs/{id}", "deleteRun",
                  "delete a finished run (or one left queued/running with no worker) with its traces and events; "
                  "works on a full disk")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .returns(204, "deleted", nullptr, "")
          .fails(404)
          .fails(409),
        sync([&d, id_of](const Request&, const http::PathParams& p) { return delete_run(d, id_of(p)); }));
  r.add(Operation("POST", "/api/runs/{id}/stop", "stopRun", "stop a queued or running run (a second stop of a run that has ended: 409)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .returns(202, "stopping (running) or stopped (was queued); confirmed: its runner saw the stop within a second",
                   schema(R"json({"type": "object", "required": ["id", "status", "confirmed"],
                     "properties": {"id": {"type": "integer"}, "status": {"type": "string", "enum": ["running", "stopped"]},
                                    "confirmed": {"type": "boolean"}}})json"))
          .fails(404)
          .fails(409),
        sync([&d, id_of](const Request&, const http::PathParams& p) { return stop_run(d, id_of(p)); }));
  r.add(Operation("PATCH", "/api/runs/{id}/params", "setRunParams",
                  "live tuning of a running run (applied between chunks, stored as events)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .takes(schema(R"({"type": "object", "additionalProperties": {"type": "number"}})"))
          .returns(200, "applied", schema(R"json({
            "type": "object",
            "properties": {
              "applied": {"type": "object", "additionalProperties": {"type": "number"}},
              "t": {"type": "number", "description": "run time of the first sample with the new values"}
            }
          })json"))
          .fails(400)
          .fails(404)
          .fails(409)
          .fails(429, "too many changes waiting for the run's next chunk"),
        [&d, id_of](const Request& q, const http::PathParams& p, http::Respond respond) {
          std::int64_t id = 0;
          try {
            id = id_of(p);
          } catch (const ApiError& e) {
            return respond(Response::error(e.status(), e.what(), e.field()));
          }
          patch_params(d, id, q, std::move(respond));
        });
  r.add(Operation("GET", "/api/runs/{id}/events", "listRunEvents", "a page of the run's events, oldest first")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .param("after", schema(R"({"type": "integer", "minimum": 0, "default": 0})"), "events with a larger id")
          .param("limit", schema(R"({"type": "integer", "minimum": 1, "maximum": 1000, "default": 100})"), "")
          .returns(200, "events", schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "total": {"type": "integer"},
              "dropped": {"type": "integer"},
              "events": {"type": "array", "items": {"$ref": "#/components/schemas/Event"}},
              "next_after": {
                "type": "integer",
                "nullable": true,
                "description": "after= of the next page; null on the last"
              }
            }
          })json"))
          .fails(400)
          .fails(404),
        sync([&d, id_of](const Request& q, const http::PathParams& p) { return events(d, id_of(p), q); }));
  r.add_stream(
      Operation("GET", "/api/runs/{id}/stream", "streamRun",
                "WebSocket: hello, frames, status, events, final; the client sends {\"set\": {...}}")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .param("max_points", schema(R"({"type": "integer", "minimum": 2})"), "decimate each frame to at most this many rows")
          .param("channels", schema(R"({"type": "string"})"), "comma-separated channel names; t is always included, first")
          .param("token", schema(R"({"type": "string"})"), "access token (browsers cannot set headers)")
          .returns(101, "switching to WebSocket", nullptr, "")
          .fails(404)
          .returns(426, "not an Upgrade: websocket request", nullptr, "")
          .on(http::Lane::kInline),
      sync([](const Request&, const http::PathParams&) -> Response {
        auto res = Response::error(426, "this endpoint is a WebSocket: send an Upgrade: websocket request");
        res.headers.emplace_back("Upgrade", "websocket");
        return res;
      }),
      [&d, id_of](const Request& q, const http::PathParams& p) -> std::unique_ptr<http::Stream> {
        const std::int64_t id = id_of(p);
        if (!d.store.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
        return std::make_unique<streams::RunStream>(d.views, id, q.query);
      });
  r.add(Operation("POST", "/api/validate", "validateRun",
                  "check an experiment as POST /api/runs would (preset resolved, scenario reconciled, warnings), queue "
                  "nothing; needs no token")
          .stores_nothing()
          .takes(ref("NewRun"))
          .returns(200, "verdict: {ok: true, scenario, warnings, experiment (canonical)} or {ok: false, error, field}", schema(R"json({
            "type": "object",
            "properties": {
              "ok": {"type": "boolean"},
              "scenario": {"type": "string"},
              "warnings": {"type": "array", "items": {"$ref": "#/components/schemas/Warning"}},
              "experiment": {"$ref": "#/components/schemas/Experiment"},
              "error": {"type": "string"},
              "field": {"type": "string"}
            }
          })json")),
        sync([&d](const Request& q, const http::PathParams&) { return validate(d, q); }));
}

}  // namespace pealab::api

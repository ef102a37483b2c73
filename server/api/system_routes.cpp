// GET /api/health, /api/version, /api/limits and /api/schema: the server itself, the bounds on
// what one request may cost, and the field table experiments are built from.
#include <boost/version.hpp>
#include <sqlite3.h>

#include "api/errors.hpp"
#include "api/routes.hpp"
#include "api/run_meta.hpp"
#include "json/experiment_schema.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

Response health(const Deps& d) {
  const auto c = d.runs.counts();
  const db::StoreHealth h = d.store.health();
  Json storage = {{"status", h.status}, {"db_bytes", h.db_bytes}, {"wal_bytes", h.wal_bytes},
                  {"reserve_bytes", h.reserve_bytes}, {"min_free_bytes", h.min_free_bytes},
                  {"accepts_work", h.accepts_work},
                  {"free_bytes", h.free_bytes ? Json(*h.free_bytes) : Json(nullptr)}};
  if (h.integrity.every_s > 0)
    storage["integrity"] = {{"ok", h.integrity.ok}, {"every_s", h.integrity.every_s}, {"took_s", h.integrity.took_s},
                            {"checked_at", h.integrity.checked_at ? Json(*h.integrity.checked_at) : Json(nullptr)},
                            {"report", h.integrity.report}};
  Json out = {{"ok", h.status == "ok"}, {"status", h.status == "ok" ? "ok" : "degraded"}, {"queued", c.queued},
              {"running", c.running}, {"storage", std::move(storage)}};
  // Loud: a store that cannot write says so (the answer stays 200: the server itself is up).
  if (h.status != "ok") out["reason"] = h.reason;
  return Response::json(200, out);
}

Response version() {
  const std::string boost = std::to_string(BOOST_VERSION / 100000) + "." + std::to_string(BOOST_VERSION / 100 % 1000);
  return Response::json(200, {{"version", PEALAB_VERSION}, {"sqlite", sqlite3_libversion()}, {"boost", boost},
                              {"schema", db::RunStore::latest_schema_version()}});
}

// The same ApiOptions fields are what the JSON edge (json::parse_experiment, the run, trace and
// compare routes) checks against, so the table cannot drift from the checks.
Response limits(const ApiOptions& o) {
  struct Row {
    const char* name;
    double value;
    const char* unit;
    const char* flag;
    const char* field;  // the JSON path a 400 names
    const char* help;
  };
  const Row rows[] = {
      {"max_values", o.limits.max_values, "values", "--max-values", "duration",
       "samples x channels of one run ((settle + duration)/dt x channels; 8 bytes each in memory)"},
      {"max_work", o.limits.max_work, "substeps", "--max-work", "duration | dt",
       "samples x RK4 substeps of one run (CPU time; the stage's fastest pole at dt sets the substeps)"},
      {"max_realtime_s", o.max_realtime_s, "s", "--max-realtime-s", "duration",
       "settle + duration of one realtime run (a worker is held for that long)"},
      {"max_response_values", o.max_response_values, "values", "--max-response-values", "",
       "samples x channels of one trace or compare answer (413 beyond)"},
      {"large_response_values", o.large_response_values, "values", "", "",
       "answers reading more than this are built at most max_large_responses at a time (503 beyond)"},
      {"max_large_responses", static_cast<double>(o.max_large_responses), "answers", "", "", ""},
      {"max_compare", static_cast<double>(o.max_compare), "runs", "", "ids", "runs in one /api/compare"},
      {"max_compare_metrics", static_cast<double>(kMaxCompareMetrics), "runs", "", "ids",
       "runs in one /api/compare?traces=false (metrics only)"},
      {"max_events", static_cast<double>(o.max_events), "events", "--max-events", "",
       "param and warning events stored per run (more are counted in events_dropped)"},
  };
  Json out = Json::object();
  for (const auto& r : rows)
    out[r.name] = {{"value", r.value}, {"unit", r.unit}, {"flag", r.flag}, {"field", r.field}, {"help", r.help}};
  return Response::json(200, out);
}

}  // namespace

void add_system_routes(Routes& r, const Deps& d) {
  constexpr auto kInline = http::Lane::kInline;
  r.group("system", "the server itself: health, versions, limits, the experiment field table");
  r.schema("FieldSpec", schema(R"json({
      "type": "object",
      "properties": {
        "name": {"type": "string"},
        "label": {"type": "string"},
        "unit": {"type": "string"},
        "default": {"type": "number"},
        "min": {"type": "number"},
        "max": {"type": "number"},
        "help": {"type": "string"},
        "integer": {"type": "boolean"}
      }
    })json"));
  r.add(Operation("GET", "/api/health", "getHealth", "liveness, queue depth, and the store's state and disk space")
          .returns(200, "ok", schema(R"json({
            "type": "object",
            "properties": {
              "ok": {"type": "boolean"},
              "queued": {"type": "integer"},
              "running": {"type": "integer"},
              "status": {
                "type": "string",
                "enum": ["ok", "degraded"],
                "description": "degraded while the database cannot be written (read-only file, replaced or deleted while serving, found damaged by the periodic check) or takes no new work (disk full: below the reserve)"
              },
              "reason": {"type": "string", "description": "why, when status is degraded"},
              "storage": {
                "type": "object",
                "properties": {
                  "status": {"type": "string", "enum": ["ok", "read_only", "degraded"]},
                  "free_bytes": {"type": "integer", "nullable": true, "description": "free on the database's file system"},
                  "db_bytes": {"type": "integer"},
                  "wal_bytes": {"type": "integer"},
                  "reserve_bytes": {
                    "type": "integer",
                    "description": "the reserve file given back when the disk is full (0 once used, until there is room again)"
                  },
                  "min_free_bytes": {
                    "type": "integer",
                    "description": "below this much free space (besides the reserve) no new work is taken: the reserve's size"
                  },
                  "accepts_work": {
                    "type": "boolean",
                    "description": "new runs, suites, studies and presets are stored (false: 507 or 503 with the reason)"
                  },
                  "integrity": {
                    "type": "object",
                    "description": "the periodic PRAGMA quick_check of the open database",
                    "properties": {
                      "ok": {"type": "boolean"},
                      "checked_at": {
                        "type": "string",
                        "nullable": true,
                        "description": "end of the last check (the first is the one at start)"
                      },
                      "every_s": {
                        "type": "number",
                        "description": "seconds between checks (--integrity-check-s; stretched to 100x a check's duration on a big database)"
                      },
                      "took_s": {"type": "number"},
                      "report": {
                        "type": "string",
                        "description": "the findings when not ok, or why the last check could not run"
                      }
                    }
                  }
                }
              }
            }
          })json"))
            .on(kInline),
        sync([&d](const Request&, const http::PathParams&) { return health(d); }));
  r.add(Operation("GET", "/api/version", "getVersion", "versions of pealab, SQLite, Boost and the schema")
          .returns(200, "versions", schema(R"json({
            "type": "object",
            "properties": {
              "version": {"type": "string"},
              "sqlite": {"type": "string"},
              "boost": {"type": "string"},
              "schema": {"type": "integer"}
            }
          })json")).on(kInline),
        sync([](const Request&, const http::PathParams&) { return version(); }));
  r.add(Operation("GET", "/api/schema", "getSchema",
                  "the experiment field table (fields, labels, units, defaults, ranges), the default experiment, trace "
                  "channels, chart groups, statuses and metric names: what the New-experiment form and the live "
                  "charts are built from")
          .returns(200, "schema", schema(R"json({
            "type": "object",
            "properties": {
              "general": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "references": {
                "type": "array",
                "items": {
                  "type": "object",
                  "properties": {
                    "type": {"type": "string"},
                    "label": {"type": "string"},
                    "help": {"type": "string"},
                    "fields": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
                    "form": {"type": "boolean"}
                  }
                }
              },
              "tone": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "disturbance": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "metrics": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "limits": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "backend": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "excitation": {
                "type": "object",
                "description": "the loop probe (experiment field excitation): where it may be added, the noise signal's fields, the most tones of a multisine probe",
                "properties": {
                  "at": {"type": "array", "items": {"type": "string"}, "description": "the probe points (u: plant input, V; y: plant output, um)"},
                  "noise": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
                  "max_tones": {"type": "integer"}
                }
              },
              "default_controller": {"type": "string"},
              "default_experiment": {"$ref": "#/components/schemas/Experiment"},
              "channels": {"type": "array", "items": {"$ref": "#/components/schemas/SignalSpec"}},
              "chart_groups": {"type": "array", "items": {"type": "object"}},
              "statuses": {"type": "array", "items": {"$ref": "#/components/schemas/Status"}},
              "finished_statuses": {
                "type": "array",
                "items": {"$ref": "#/components/schemas/Status"},
                "description": "the statuses a run ends in"
              },
              "active_statuses": {
                "type": "array",
                "items": {"$ref": "#/components/schemas/Status"},
                "description": "the statuses of a run still queued or running"
              },
              "bad_statuses": {
                "type": "array",
                "items": {"$ref": "#/components/schemas/Status"},
                "description": "the statuses of a run that went wrong"
              },
              "metric_names": {"type": "array", "items": {"type": "object"}},
              "resonance": {"type": "array", "items": {"$ref": "#/components/schemas/FieldSpec"}},
              "max_tones": {"type": "integer"},
              "max_disturbances": {"type": "integer"},
              "suggested": {"type": "object", "description": "values the form suggests for a new tone or disturbance"},
              "paper_table2": {"type": "object", "description": "the paper's Table 2: metric -> scenario -> controller -> value"},
              "table2_rows": {
                "type": "array",
                "items": {"type": "array", "items": {"type": "string"}},
                "description": "the rows of Table 2: metric, unit, scenario, window, window label"
              },
              "gain_sets": {"type": "array", "items": {"type": "object"}, "description": "the gain sets of the paper suite"}
            }
          })json"))
            .on(kInline),
        sync([](const Request&, const http::PathParams&) { return Response::json(200, json::schema_json()); }));
  r.add(Operation("GET", "/api/limits", "getLimits",
                  "the bounds on one request's cost, as pealab serve was started (value, unit, flag, the field a 400 "
                  "names)")
          .returns(200, "limits by name", schema(R"json({
            "type": "object",
            "additionalProperties": {
              "type": "object",
              "properties": {
                "value": {"type": "number"},
                "unit": {"type": "string"},
                "flag": {"type": "string"},
                "field": {"type": "string"},
                "help": {"type": "string"}
              }
            }
          })json")),
        sync([&d](const Request&, const http::PathParams&) { return limits(d.options); }));
}

}  // namespace pealab::api

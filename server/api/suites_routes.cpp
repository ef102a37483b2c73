// The paper suite (core/experiment/paper_suite): POST /api/suites/paper queues it as stored runs,
// GET /api/suites/{id} evaluates it with the same core code as `pealab suite paper`; GET
// /api/suites lists them, DELETE /api/suites/{id} removes one with all its runs.
#include <algorithm>
#include <cmath>

#include "api/errors.hpp"
#include "api/routes.hpp"
#include "experiment/paper_suite.hpp"
#include "json/json_body.hpp"
#include "json/suite_json.hpp"
#include "presets/presets.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

// The suite answer's row windows: their ids come from the one list the suite itself uses.
Json with_window_ids(Json suite) {
  auto& ids = suite["properties"]["rows"]["items"]["properties"]["window"]["properties"]["id"]["enum"];
  ids = Json::array();
  for (const auto id : kSuiteWindowIds) ids.push_back(std::string(id));
  return suite;
}

double number_or_nan(const Json& j, const char* key) {
  auto it = j.find(key);
  return it != j.end() && it->is_number() ? it->get<double>() : NAN;
}

// The stored run as the suite evaluation sees it (status, metrics, finals): exactly what the
// worker computed, read back (JSON keeps doubles bit for bit; null stands for NaN).
SuiteJobResult stored_result(const db::RunRow& row) {
  SuiteJobResult r;
  if (row.status == "completed") r.status = RunStatus::kCompleted;
  else if (row.status == "diverged") r.status = RunStatus::kDiverged;
  else r.status = RunStatus::kStopped;  // stopped, failed or interrupted: no result to count
  if (row.metrics_json) {
    const Json m = Json::parse(*row.metrics_json, nullptr, false);
    if (m.is_object()) {
      r.metrics.e_rl = number_or_nan(m, "e_rl");
      r.metrics.e_rms = number_or_nan(m, "e_rms");
      r.metrics.e_max = number_or_nan(m, "e_max");
      r.metrics.u_rms = number_or_nan(m, "u_rms");
      r.metrics.du_max = number_or_nan(m, "du_max");
      r.metrics.stroke = number_or_nan(m, "stroke");
      r.metrics.e_rms_true = number_or_nan(m, "e_rms_true");
      r.metrics.e_max_true = number_or_nan(m, "e_max_true");
      r.metrics.e_rl_true = number_or_nan(m, "e_rl_true");
      r.metrics.e_max_run = number_or_nan(m, "e_max_run");
      r.metrics.e_rms_transient = number_or_nan(m, "e_rms_transient");
      r.metrics.settling_time = number_or_nan(m, "settling_time");
      r.metrics.samples = m.value("samples", std::size_t{0});
    }
  }
  if (row.finals_json) {
    const Json f = Json::parse(*row.finals_json, nullptr, false);
    if (f.is_object())
      for (const auto& [name, v] : f.items()) r.finals.emplace_back(name, v.is_number() ? v.get<double>() : NAN);
  }
  return r;
}

Response create_suite(const Deps& d, const Request& req) {
  Json body = req.body.empty() ? Json::object() : json::parse_body(req.body);
  if (!body.is_object()) throw ApiError(400, "expected an object like {\"gains\": \"both\"}");
  for (const auto& [k, v] : body.items())
    if (k != "gains") throw ApiError(400, "unknown field (allowed: gains)", k);
  const Json g = body.value("gains", Json("all"));
  const auto sets_chosen = g.is_string() ? presets::gain_choice(g.get<std::string>()) : std::nullopt;
  if (!sets_chosen) {
    std::string allowed;
    for (const auto& c : presets::gain_choices()) allowed += (allowed.empty() ? "" : ", ") + c;
    throw ApiError(400, "expected one of " + allowed + ", got " + g.dump(), "gains");
  }
  const std::string gains = g;
  const std::vector<Gains> sets = *sets_chosen;

  std::vector<SuiteJob> jobs;
  try {
    jobs = paper_suite_jobs(sets, presets::tuned_lookup());
  } catch (const std::invalid_argument& e) {
    throw ApiError(409, std::string("cannot build the suite: ") + e.what(), "gains");
  }
  std::vector<runs::BatchJob> batch;
  batch.reserve(jobs.size());
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const SuiteJob& job = jobs[i];
    ExperimentConfig cfg = job.config;
    cfg.name = "paper suite: " + job.controller + (job.feedforward ? "+ff" : "") + " " + job.scenario + " (" + to_string(job.gains) +
               (job.variant == kNominal ? "" : ", " + job.variant) + ")";
    Json descriptor = {{"index", i}, {"controller", job.controller}, {"feedforward", job.feedforward},
                       {"scenario", job.scenario}, {"gains", to_string(job.gains)}, {"variant", job.variant}};
    // The finals the claims need, computed by the worker from the finished experiment.
    runs::Summarizer summarize = [job](const Experiment& exp) {
      Json finals = Json::object();
      for (const auto& [name, v] : summarize_suite_job(job, exp).finals) finals[name] = json::finite_or_null(v);
      return finals;
    };
    batch.push_back({std::move(cfg), std::move(descriptor), std::move(summarize)});
  }
  std::pair<std::int64_t, std::vector<std::int64_t>> ids;
  try {
    ids = d.runs.submit_suite("paper", gains, batch);
  } catch (const runs::QueueFull& e) {
    auto r = Response::error(503, e.what());
    r.headers.emplace_back("Retry-After", "10");
    return r;
  }
  auto r = Response::json(201, {{"id", ids.first}, {"run_ids", ids.second}, {"status", "running"}, {"total", jobs.size()}});
  r.headers.emplace_back("Location", "/api/suites/" + std::to_string(ids.first));
  return r;
}

// Where a suite stands, from its stored runs (in job order when none was deleted).
struct SuiteState {
  std::vector<db::RunRow> rows;
  std::size_t done = 0;       // runs in a final state
  std::size_t deleted = 0;    // jobs whose run is gone
  Json missing = Json::array();  // runs that ended without a result: {run_id, status, error}
  std::string status;         // running | incomplete | completed
};

SuiteState suite_state(db::RunStore& store, std::int64_t id, std::size_t jobs) {
  SuiteState st;
  db::RunFilter f;
  f.suite_id = id;
  f.sort = "created_at";  // id order = job order (the runs were created in one transaction)
  f.limit = 100000;
  st.rows = store.list_runs(f).runs;
  std::sort(st.rows.begin(), st.rows.end(), [](const auto& a, const auto& b) { return a.id < b.id; });
  st.deleted = jobs > st.rows.size() ? jobs - st.rows.size() : 0;
  bool active = false;
  for (const auto& r : st.rows) {
    if (!db::is_terminal_status(r.status)) {
      active = true;
      continue;
    }
    ++st.done;
    // A result is a run that got to its end: completed, or diverged (a measured outcome the Table
    // reports). Stopped, failed and interrupted runs measured nothing.
    if (r.status != "completed" && r.status != "diverged")
      st.missing.push_back({{"run_id", r.id}, {"status", r.status}, {"error", r.error ? Json(*r.error) : Json(nullptr)}});
  }
  st.status = active ? "running" : (st.deleted || !st.missing.empty() ? "incomplete" : "completed");
  return st;
}

// The Table 2 analogue and the claims of a completed suite (rows[i] is job i).
Json evaluate(const Json& descriptors, const std::vector<db::RunRow>& rows) {
  std::vector<SuiteJob> jobs;
  std::vector<SuiteJobResult> results;
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const Json& d = descriptors[i];
    SuiteJob job;
    job.controller = d.value("controller", "");
    job.scenario = d.value("scenario", "");
    job.gains = parse_gains(d.value("gains", "paper")).value_or(Gains::kPaper);
    job.feedforward = d.value("feedforward", false);
    job.variant = d.value("variant", std::string(kNominal));
    jobs.push_back(std::move(job));
    results.push_back(stored_result(rows[i]));
  }
  const SuiteReport rep = evaluate_paper_suite(jobs, results);
  Json report = json::to_json(rep);
  // A row links to the run of its job (the hybrid job has a row per window).
  for (std::size_t i = 0; i < rep.rows.size(); ++i)
    if (rep.rows[i].job < rows.size()) report["rows"][i]["run_id"] = rows[rep.rows[i].job].id;
  // How the tuned sets were searched (the embedded presets' convergence reports, as of the
  // evaluation; cached with the result).
  std::vector<Gains> sets;
  for (const auto& j : jobs)
    if (std::find(sets.begin(), sets.end(), j.gains) == sets.end()) sets.push_back(j.gains);
  report["tuning"] = presets::tuning_json(sets);
  return report;
}

Response get_suite(const Deps& d, std::int64_t id) {
  const auto suite = d.store.get_suite(id);
  if (!suite) throw ApiError(404, "no suite " + std::to_string(id));
  const Json descriptors = Json::parse(suite->jobs_json, nullptr, false);
  if (!descriptors.is_array()) throw ApiError(500, "suite " + std::to_string(id) + " has a damaged job list");

  const SuiteState st = suite_state(d.store, id, descriptors.size());
  Json run_ids = Json::array();
  for (const auto& r : st.rows) run_ids.push_back(r.id);
  Json out = {{"id", id}, {"kind", suite->kind}, {"gains", suite->gains}, {"created_at", suite->created_at},
              {"done", st.done}, {"total", descriptors.size()}, {"run_ids", run_ids}, {"status", st.status},
              {"claims_evaluated", false}, {"rows", Json::array()}, {"claims", Json::array()}};
  if (st.status == "incomplete") {
    // Not every job has a result: the Table and the claims would rest on part of the suite.
    out["missing"] = st.missing;
    out["deleted"] = st.deleted;
    std::string why;
    if (!st.missing.empty()) why = std::to_string(st.missing.size()) + " runs ended without a result";
    if (st.deleted) why += std::string(why.empty() ? "" : ", ") + std::to_string(st.deleted) + " runs were deleted";
    out["error"] = why + ": the claims are not evaluated (start a new suite)";
    return Response::json(200, out);
  }
  if (st.status != "completed") return Response::json(200, out);
  // Cached by the writer when the last run was stored; a GET never writes (an older database's
  // suite without a cache is evaluated here, each time, and not stored).
  Json report;
  if (suite->result_json) report = Json::parse(*suite->result_json, nullptr, false);
  if (!report.is_object()) report = evaluate(descriptors, st.rows);
  out["claims_evaluated"] = true;
  out["rows"] = report.value("rows", Json::array());
  out["claims"] = report.value("claims", Json::array());
  out["tuning"] = report.value("tuning", Json::object());
  return Response::json(200, out);
}

Response list_suites(const Deps& d) {
  Json out = Json::array();
  for (const auto& s : d.store.list_suites())
    out.push_back({{"id", s.id}, {"kind", s.kind}, {"gains", s.gains}, {"created_at", s.created_at},
                   {"runs", s.runs}, {"active", s.active}});
  return Response::json(200, out);
}

Response delete_suite(const Deps& d, std::int64_t id) {
  switch (d.store.remove_suite(id)) {
    case db::RemoveResult::kRemoved: return no_content();
    case db::RemoveResult::kNotFound: throw ApiError(404, "no suite " + std::to_string(id));
    case db::RemoveResult::kActive:
      throw ApiError(409, "suite " + std::to_string(id) + " still has queued or running runs: stop them (or wait) first");
  }
  throw ApiError(500, "unreachable");
}

}  // namespace

void cache_suite_if_complete(db::RunStore& store, std::int64_t run_id) {
  const auto run = store.get_run(run_id);
  if (!run || !run->suite_id) return;
  const auto suite = store.get_suite(*run->suite_id);
  if (!suite || suite->result_json) return;
  const Json descriptors = Json::parse(suite->jobs_json, nullptr, false);
  if (!descriptors.is_array()) return;
  const SuiteState st = suite_state(store, suite->id, descriptors.size());
  if (st.status != "completed") return;
  store.set_suite_result(suite->id, evaluate(descriptors, st.rows).dump());
}

void add_suite_routes(Routes& r, const Deps& d) {
  r.group("suites", "the paper suite: its runs, Table 2 and the claims");
  r.add(Operation("POST", "/api/suites/paper", "createPaperSuite", "queue the paper suite as stored runs")
          .takes(schema(R"json({
            "type": "object",
            "properties": {
              "gains": {
                "type": "string",
                "enum": ["paper", "tuned", "tuned_realistic", "both", "all"],
                "default": "all",
                "description": "a gain set (GET /api/schema gain_sets), both (paper + tuned) or all (paper and every tuned set with committed presets)"
              }
            }
          })json"), false)
          .returns(201, "queued", schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "run_ids": {"type": "array", "items": {"type": "integer"}},
              "total": {"type": "integer", "description": "runs queued"},
              "status": {"type": "string"}
            }
          })json"))
          .fails(400),
        sync([&d](const Request& q, const http::PathParams&) { return create_suite(d, q); }));
  r.add(Operation("GET", "/api/suites", "listSuites", "every suite, newest first, with its run counts")
          .returns(200, "suites", schema(R"json({
            "type": "array",
            "items": {
              "type": "object",
              "properties": {
                "id": {"type": "integer"},
                "kind": {"type": "string"},
                "gains": {"type": "string"},
                "created_at": {"type": "string"},
                "runs": {"type": "integer"},
                "active": {"type": "integer", "description": "runs queued or running"}
              }
            }
          })json")),
        sync([&d](const Request&, const http::PathParams&) { return list_suites(d); }));
  r.add(Operation("GET", "/api/suites/{id}", "getSuite", "suite progress, then Table 2 rows and the claims' verdicts")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "suite id")
          .returns(200, "suite", with_window_ids(schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "kind": {"type": "string", "description": "what the suite runs (the paper suite: paper)"},
              "gains": {"type": "string"},
              "created_at": {"type": "string", "format": "date-time"},
              "status": {
                "type": "string",
                "enum": ["running", "incomplete", "completed"],
                "description": "completed only when every run ended with a result (completed or diverged); incomplete when runs were stopped, failed, interrupted or deleted"
              },
              "done": {"type": "integer"},
              "total": {"type": "integer"},
              "run_ids": {"type": "array", "items": {"type": "integer"}},
              "rows": {
                "type": "array",
                "description": "the Table 2 analogue: a row per job and metrics window (the hybrid job has two: whole run and after the step)",
                "items": {
                  "type": "object",
                  "properties": {
                    "controller": {"type": "string"},
                    "feedforward": {"type": "boolean", "description": "a baseline run with its model-inverse feedforward"},
                    "label": {"type": "string", "description": "the table column (controller, +ff)"},
                    "scenario": {"type": "string"},
                    "gains": {"type": "string"},
                    "variant": {
                      "type": "string",
                      "description": "stage variant (nominal, perturbed, realistic) or identification"
                    },
                    "stage": {"type": "string", "description": "the stage variant the run used"},
                    "window": {
                      "type": "object",
                      "properties": {
                        "id": {"type": "string", "description": "the window"},
                        "label": {"type": "string"},
                        "from": {"type": "number"},
                        "to": {"type": "number"}
                      }
                    },
                    "status": {"type": "string"},
                    "metrics": {"type": "object"},
                    "diagnostics": {"$ref": "#/components/schemas/Diagnostics"},
                    "saturated": {"type": "boolean", "description": "more than 1 % of the window at a DAC rail: marked, never best"},
                    "margins": {"$ref": "#/components/schemas/LoopMargins"},
                    "finals": {"type": "object"},
                    "paper": {"type": "object"},
                    "run_id": {"type": "integer"}
                  }
                }
              },
              "claims": {
                "type": "array",
                "items": {
                  "type": "object",
                  "properties": {
                    "id": {"type": "string"},
                    "text": {"type": "string"},
                    "gains": {"type": "string"},
                    "variant": {"type": "string", "description": "the stage the claim is judged on"},
                    "holds": {"type": "boolean"},
                    "evidence": {"type": "string"},
                    "origin": {
                      "type": "string",
                      "enum": ["paper", "pealab"],
                      "description": "the paper's claim, or pealab's own check"
                    }
                  }
                }
              },
              "claims_evaluated": {"type": "boolean"},
              "missing": {
                "type": "array",
                "description": "incomplete: the runs without a result",
                "items": {
                  "type": "object",
                  "properties": {
                    "run_id": {"type": "integer"},
                    "status": {"type": "string"},
                    "error": {"type": "string", "nullable": true}
                  }
                }
              },
              "deleted": {"type": "integer", "description": "incomplete: runs of the suite that were deleted"},
              "error": {"type": "string", "description": "incomplete: why the claims are not evaluated"},
              "tuning": {
                "type": "object",
                "description": "per tuned gain set and controller, how its preset was searched: {\"<gain set>\": {\"<type>\": {\"stage\", \"budget\", \"seed\", \"cost\", \"paper_cost\", \"tuned\", \"convergence\": {\"rule\", \"budget_per_dim\", \"dims\", \"budget\", \"stage\", \"late_share\", \"best_seed\", \"spread\", \"worst_late_improvement\", \"seeds\": [{\"seed\", \"cost\", \"paper_cost\", \"evaluations\", \"late_improvement\", \"steps\": [[evaluation, best]]}]}}}} (the presets the server embedded when the suite was evaluated)"
              }
            }
          })json")))
          .fails(404),
        sync([&d](const Request&, const http::PathParams& p) { return get_suite(d, parse_id(p.at("id"), "suite")); }));
  r.add(Operation("DELETE", "/api/suites/{id}", "deleteSuite",
                  "delete a suite with all its runs (traces, events) in one transaction; 409 while any run is queued "
                  "or running")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "suite id")
          .returns(204, "deleted", nullptr, "")
          .fails(404)
          .fails(409),
        sync([&d](const Request&, const http::PathParams& p) { return delete_suite(d, parse_id(p.at("id"), "suite")); }));
}

}  // namespace pealab::api

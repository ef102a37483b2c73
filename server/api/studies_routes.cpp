// The /api/studies routes: post a study spec, follow its progress and runs, stop it, re-run one
// point with its trace.
#include <algorithm>
#include <charconv>
#include <map>

#include "api/errors.hpp"
#include "api/routes.hpp"
#include "api/submission.hpp"
#include "experiment/config_warnings.hpp"
#include "studies/study_manager.hpp"
#include "json/json_body.hpp"
#include "json/study_json.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

std::int64_t parse_index(const std::string& s) {
  std::int64_t v = -1;
  const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
  if (s.empty() || r.ec != std::errc() || r.ptr != s.data() + s.size() || v < 0) throw ApiError(404, "no point '" + s + "'");
  return v;
}

// The warnings its points deserve (a metrics window shorter than a period at low frequencies, a
// reference above Nyquist...), one entry per code with how many points and the first one. At
// most kChecked points are looked at, spread over the study.
Json study_warnings(const json::Study& s) {
  constexpr std::size_t kChecked = 2000;
  const std::size_t n = s.size(), step = std::max<std::size_t>(1, n / kChecked);
  struct Seen {
    ConfigWarning first;
    std::size_t first_point = 0, points = 0;
  };
  std::map<std::string, Seen> seen;
  std::vector<std::string> order;
  for (std::size_t k = 0; k < n; k += step)
    for (auto& w : config_warnings(s.experiment(k))) {
      auto [it, fresh] = seen.try_emplace(w.code);
      if (fresh) {
        it->second.first = std::move(w);
        it->second.first_point = k;
        order.push_back(it->first);
      }
      ++it->second.points;
    }
  Json out = Json::array();
  for (const auto& code : order) {
    const Seen& x = seen.at(code);
    out.push_back({{"code", code}, {"field", x.first.field}, {"message", x.first.message},
                   {"points", std::min(n, x.points * step)}, {"first_point", x.first_point}});
  }
  return out;
}

}  // namespace

void add_study_routes(Routes& r, const Deps& d) {
  studies::StudyManager& m = *d.studies;
  r.group("studies", "grid sweeps and Monte-Carlo studies, metrics only");
  r.add(Operation("POST", "/api/studies", "createStudy",
                  "run a study (grid sweep and/or Monte-Carlo) on the worker pool, stored as one group, metrics only "
                  "(traces of the best and worst keep_traces points)")
          .takes(schema(R"json({
            "type": "object",
            "description": "study spec: {name, base: EXPERIMENT, grid: {PATH: [v...] | {linspace: [a,b,n]} | {logspace: [a,b,n]}}} and/or Monte-Carlo {samples, seed, vary: {PATH: {relative: r} | {uniform: [lo,hi]} | {normal: [mean,std]}}}; keep_traces (0..50, default 3), rank_by (e_rms default)",
            "required": ["base"],
            "properties": {
              "name": {"type": "string"},
              "base": {"type": "object"},
              "grid": {"type": "object"},
              "samples": {"type": "integer", "minimum": 1, "maximum": 100000},
              "seed": {"type": "integer", "minimum": 0},
              "vary": {"type": "object"},
              "keep_traces": {"type": "integer", "minimum": 0, "maximum": 50, "default": 3},
              "rank_by": {"type": "string", "enum": ["e_rl", "e_rms", "e_max", "u_rms", "du_max"], "default": "e_rms"}
            }
          })json"))
          .returns(201, "queued", schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "status": {"type": "string"},
              "points": {"type": "integer"},
              "url": {"type": "string"},
              "warnings": {
                "type": "array",
                "description": "one per warning code its points deserve: how many points (estimated from at most 2000 spread over the study) and the first",
                "items": {
                  "type": "object",
                  "properties": {
                    "code": {"type": "string"},
                    "field": {"type": "string"},
                    "message": {"type": "string"},
                    "points": {"type": "integer"},
                    "first_point": {"type": "integer"}
                  }
                }
              }
            }
          })json"))
          .fails(400),
        sync([&m, &d](const Request& q, const http::PathParams&) {
          // From the text: the axes run in the order the spec writes them. A base's
          // controller.preset: the saved presets, then the built-in ones, per point's type.
          auto study = std::make_shared<const json::Study>(json::Study::parse_text(q.body, d.parse_limits(), preset_lookup(d.store)));
          Json warnings = study_warnings(*study);
          const std::int64_t id = m.submit(study);
          return Response::json(201, {{"id", id}, {"status", "running"}, {"points", study->size()},
                                      {"url", "/api/studies/" + std::to_string(id)}, {"warnings", std::move(warnings)}});
        }));
  r.add(Operation("GET", "/api/studies", "listStudies", "the 100 newest studies")
          .returns(200, "studies", schema(R"json({"type": "object", "properties": {"studies": {"type": "array", "items": {"type": "object"}}}})json")),
        sync([&m](const Request&, const http::PathParams&) {
          return Response::json(200, {{"studies", m.list()}});
        }));
  r.add(Operation("GET", "/api/studies/{id}", "getStudy",
                  "status, progress, ETA and the runs list (same entries as pealab study --json, plus run_id and "
                  "trace)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "study id")
          .returns(200, "study", schema(R"json({
            "type": "object",
            "properties": {
              "id": {"type": "integer"},
              "name": {"type": "string"},
              "kind": {"type": "string", "enum": ["grid", "monte_carlo", "grid_monte_carlo"]},
              "status": {
                "type": "string",
                "enum": [
                  "running",
                  "stopping",
                  "completed",
                  "completed_with_failures",
                  "stopped",
                  "failed",
                  "interrupted"
                ],
                "description": "completed: every point ran (completed or diverged); completed_with_failures: some points failed (each a failed run with its reason, or counted as missing when it could not be stored); failed: none ran"
              },
              "points": {"type": "integer"},
              "done": {"type": "integer"},
              "progress": {"type": "number", "minimum": 0, "maximum": 1},
              "elapsed_s": {"type": "number"},
              "eta_s": {"type": "number", "nullable": true},
              "axes": {"type": "array", "items": {"type": "string"}},
              "spec": {"type": "object"},
              "source": {"type": "string", "enum": ["server", "merge"]},
              "created_at": {"type": "string"},
              "runs": {
                "type": "array",
                "items": {
                  "type": "object",
                  "properties": {
                    "index": {"type": "integer"},
                    "point": {"type": "object", "description": "{PATH: VALUE}"},
                    "status": {"type": "string"},
                    "metrics": {"type": "object", "nullable": true},
                    "run_id": {"type": "integer"},
                    "trace": {"type": "boolean", "description": "channels are stored for this run"},
                    "reason": {"type": "string"}
                  }
                }
              },
              "counts": {
                "type": "object",
                "description": "runs per status, and `missing`: points without a stored run",
                "additionalProperties": {"type": "integer"}
              },
              "error": {
                "type": "string",
                "description": "how many points failed and the first reasons (absent when none did)"
              },
              "finished_at": {"type": "string"}
            }
          })json"))
          .fails(404),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          Json j = m.get(id);
          if (j.is_null()) throw ApiError(404, "no study " + std::to_string(id));
          return Response::json(200, j);
        }));
  r.add(Operation("DELETE", "/api/studies/{id}", "deleteStudy",
                  "delete a study with all its runs in one transaction, giving the space back to the file system; "
                  "409 while it is running (stop it first)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "study id")
          .returns(204, "deleted", nullptr, "")
            .fails(404)
            .fails(409),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          switch (m.remove(id)) {
            case db::RemoveResult::kRemoved: {
              Response r;
              r.status = 204;
              r.content_type.clear();
              return r;
            }
            case db::RemoveResult::kNotFound: throw ApiError(404, "no study " + std::to_string(id));
            case db::RemoveResult::kActive: break;
          }
          throw ApiError(409, "study " + std::to_string(id) + " is running: stop it (POST /api/studies/" +
                                  std::to_string(id) + "/stop) and wait for it to end first");
        }));
  r.add(Operation("POST", "/api/studies/{id}/stop", "stopStudy",
                  "cancel: points not yet started are skipped; the study ends stopped")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "study id")
          .returns(202, "stopping", nullptr, "")
          .fails(404)
          .fails(409),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          switch (m.stop(id)) {
            case studies::StudyManager::StopOutcome::kNotFound: throw ApiError(404, "no study " + std::to_string(id));
            case studies::StudyManager::StopOutcome::kAlreadyEnded: throw ApiError(409, "the study has already ended");
            case studies::StudyManager::StopOutcome::kStopping: break;
          }
          return Response::json(202, {{"id", id}, {"status", "stopping"}});
        }));
  r.add(Operation("POST", "/api/studies/{id}/runs/{index}/rerun", "rerunStudyPoint",
                  "run one point again with its trace (an ordinary stored run that takes the point's place)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "study id")
          .path_param("index", schema(R"({"type": "integer", "minimum": 0})"), "point index")
          .returns(202, "queued", schema(R"json({"type": "object", "properties": {"run_id": {"type": "integer"}, "url": {"type": "string"}}})json"))
          .fails(404),
        sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          const std::int64_t index = parse_index(p.at("index"));
          const auto run = m.rerun(id, index);
          if (!run) throw ApiError(404, "no point " + std::to_string(index) + " in study " + std::to_string(id));
          return Response::json(202, {{"run_id", *run}, {"url", "/api/runs/" + std::to_string(*run)}});
        }));
}

}  // namespace pealab::api

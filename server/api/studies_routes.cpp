#include "api/studies_routes.hpp"

#include <charconv>

#include "api/api.hpp"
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

}  // namespace

void add_study_routes(http::Router& r, studies::StudyManager& m, const json::ParseLimits& limits) {
  r.add("POST", "/api/studies", sync([&m, limits](const Request& q, const http::PathParams&) {
          // From the text: the axes run in the order the spec writes them.
          auto study = std::make_shared<const json::Study>(json::Study::parse_text(q.body, limits));
          const std::int64_t id = m.submit(study);
          return Response::json(201, {{"id", id}, {"status", "running"}, {"points", study->size()},
                                      {"url", "/api/studies/" + std::to_string(id)}});
        }));
  r.add("GET", "/api/studies", sync([&m](const Request&, const http::PathParams&) {
          return Response::json(200, {{"studies", m.list()}});
        }));
  r.add("GET", "/api/studies/{id}", sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          Json j = m.get(id);
          if (j.is_null()) throw ApiError(404, "no study " + std::to_string(id));
          return Response::json(200, j);
        }));
  r.add("DELETE", "/api/studies/{id}", sync([&m](const Request&, const http::PathParams& p) {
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
  r.add("POST", "/api/studies/{id}/stop", sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          switch (m.stop(id)) {
            case studies::StudyManager::StopOutcome::kNotFound: throw ApiError(404, "no study " + std::to_string(id));
            case studies::StudyManager::StopOutcome::kAlreadyEnded: throw ApiError(409, "the study has already ended");
            case studies::StudyManager::StopOutcome::kStopping: break;
          }
          return Response::json(202, {{"id", id}, {"status", "stopping"}});
        }));
  r.add("POST", "/api/studies/{id}/runs/{index}/rerun", sync([&m](const Request&, const http::PathParams& p) {
          const std::int64_t id = parse_id(p.at("id"), "study");
          const std::int64_t index = parse_index(p.at("index"));
          const auto run = m.rerun(id, index);
          if (!run) throw ApiError(404, "no point " + std::to_string(index) + " in study " + std::to_string(id));
          return Response::json(202, {{"run_id", *run}, {"url", "/api/runs/" + std::to_string(*run)}});
        }));
}

}  // namespace pealab::api

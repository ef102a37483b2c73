#pragma once
// What a researcher keeps on a run and finds runs by: its tags and note (PATCH /api/runs/{id}),
// and the list's filters by tag and by conditions on metrics, params and config values
// (GET /api/runs?tag=a,b&where=metrics.e_rms<0.01,params.kp>=1). Each bad value is a 400 naming
// the field and what is allowed.
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "db/run_store.hpp"
#include "http/message.hpp"

namespace pealab::api {

/// Runs one GET /api/compare?traces=false compares (metrics only; with traces: max_compare).
inline constexpr std::size_t kMaxCompareMetrics = 500;

/// A PATCH /api/runs/{id} body, checked: {"tags": [...]} and/or {"note": "..."}.
struct RunMetaPatch {
  std::optional<std::vector<std::string>> tags;
  std::optional<std::string> note;
};
/// Throws ApiError 400 naming the field ("tags[2]", "note", or the unknown key).
RunMetaPatch parse_run_meta(const nlohmann::json& body);

/// Adds ?tag= (all of the comma-separated tags) and ?where= (every comma-separated condition)
/// to `f`. A condition is PATH OP VALUE: PATH metrics.NAME (a stored metric, also
/// metrics.diagnostics.NAME), params.NAME (a controller parameter) or config.PATH (any field of
/// the experiment, e.g. config.reference.frequency); OP one of < <= > >= = !=; VALUE a number
/// (or, with = and !=, a text). Throws ApiError 400 naming `tag` or `where`.
void add_run_filters(const http::Request& req, db::RunFilter& f);

}  // namespace pealab::api

#pragma once
// The /api/studies routes (api.md "Studies"): post a study spec, follow its progress and runs,
// stop it, re-run one point with its trace.
#include "http/router.hpp"
#include "json/experiment_json.hpp"
#include "studies/study_manager.hpp"

namespace pealab::api {

/// Adds POST /api/studies, GET /api/studies, GET /api/studies/{id}, POST /api/studies/{id}/stop
/// and POST /api/studies/{id}/runs/{index}/rerun to `r`.
void add_study_routes(http::Router& r, studies::StudyManager& studies, const json::ParseLimits& limits);

}  // namespace pealab::api

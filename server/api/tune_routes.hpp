#pragma once
// The /api/tune routes (api.md "Tuning jobs"): start `pealab tune`'s search as a job, follow its
// progress and convergence, stop it; the result becomes a named gain preset.
#include <nlohmann/json.hpp>

#include "http/router.hpp"
#include "studies/tune_manager.hpp"

namespace pealab::api {

/// Budget bounds of a job posted to POST /api/tune (evaluations; each = one run per scenario).
inline constexpr int kMinTuneBudget = 2;
inline constexpr int kMaxTuneBudget = 5000;

/// Checks a POST /api/tune body; throws ApiError 400 naming the field (and the allowed values).
studies::TuneRequest parse_tune_request(const nlohmann::json& body);

/// Adds POST /api/tune, GET /api/tune, GET /api/tune/{id} and POST /api/tune/{id}/stop to `r`.
void add_tune_routes(http::Router& r, studies::TuneManager& jobs);

}  // namespace pealab::api

#pragma once
// What POST /api/tune accepts (add_tune_routes, api/routes.hpp): a job runs `pealab tune`'s search;
// its result becomes a named gain preset.
#include <nlohmann/json.hpp>

#include "studies/tune_manager.hpp"

namespace pealab::api {

/// Budget bounds of a job posted to POST /api/tune (evaluations; each = one run per scenario).
inline constexpr int kMinTuneBudget = 2;
inline constexpr int kMaxTuneBudget = 5000;

/// Checks a POST /api/tune body; throws ApiError 400 naming the field (and the allowed values).
studies::TuneRequest parse_tune_request(const nlohmann::json& body);

}  // namespace pealab::api

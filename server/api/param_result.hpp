#pragma once
// HTTP face of a live parameter change (PATCH /api/runs/{id}/params and the WebSocket `set`).
#include <nlohmann/json.hpp>

#include "runs/live_run.hpp"

namespace pealab::api {

/// 200 applied, 400 invalid, 404 no run, 409 not running, 429 busy.
unsigned param_status(const runs::ParamResult& r) noexcept;
/// {"applied": {...}, "t": ...} or {"error": ..., "field": ...} (field only when known).
nlohmann::json param_body(const runs::ParamResult& r);

}  // namespace pealab::api

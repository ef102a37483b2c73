#pragma once
// GET /api/runs/{id}/frf?input=xd&output=x: the frequency response of a stored chirp or
// multisine run (core/signal/frf: Welch H1 with coherence).
#include "http/router.hpp"

namespace pealab::api {

class Api;

/// Adds GET /api/runs/{id}/frf to `r`.
void add_frf_route(http::Router& r, const Api& api);

}  // namespace pealab::api

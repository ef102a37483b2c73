#pragma once
// The OpenAPI 3.0.3 document of the REST API, generated from the route table (api/route_table.hpp):
// every operation as its route declares it (operationId, parameters, request body, answers), the
// answers the gate gives before any handler runs (421, 403, 401, 413, 415, 503), and the component
// schemas the routes declared, the experiment's among them made from the field tables. Served at
// GET /api/openapi.json; never written by hand.
#include <nlohmann/json.hpp>
#include <string>

#include "api/route_table.hpp"

namespace pealab::api {

/// The document of `routes`; `version` is info.version (this build's version).
nlohmann::json openapi_document(const Routes& routes, const std::string& version);

}  // namespace pealab::api

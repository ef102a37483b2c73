#pragma once
// The OpenAPI 3 document of the REST API (server/api/openapi.json, embedded at build time).
namespace pealab::api {

/// The document's text as written in server/api/openapi.json.
const char* openapi_document() noexcept;

}  // namespace pealab::api

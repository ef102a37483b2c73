#pragma once
// The API's route table: each route is declared once, next to its handler (add_X_routes in
// X_routes.cpp), with what the OpenAPI document says of it: its operation id and summary, the
// lane it runs on, its parameters, its request body and its answers. The document is generated
// from these declarations (api/openapi.cpp), so it lists exactly the routes the server has.
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

#include "http/router.hpp"
#include "http/stream.hpp"

namespace pealab::api {

/// A query parameter of an operation (path placeholders are declared by the path itself).
struct Parameter {
  std::string name;
  nlohmann::json schema;  ///< JSON Schema of the value
  std::string description;
  bool required = false;
};

/// One answer of an operation: its status, what it means, and the schema of its JSON body
/// (null: no JSON body; `content_type` says what the body is then).
struct Reply {
  unsigned status = 200;
  std::string description;
  nlohmann::json schema = nullptr;
  std::string content_type = "application/json";
};

/// What the document says of one route. Built fluently:
///   Operation("GET", "/api/runs/{id}", "getRun", "run detail").returns(200, "the run", ref("RunDetail"))
struct Operation {
  Operation(std::string method, std::string path, std::string id, std::string summary)
      : method(std::move(method)), path(std::move(path)), id(std::move(id)), summary(std::move(summary)) {}

  std::string method, path;
  std::string id;       ///< operationId (camelCase, unique)
  std::string summary;
  std::string description;
  std::string tag;      ///< the resource group (set by Routes::group)
  http::Lane lane = http::Lane::kLight;
  std::vector<Parameter> path_params;  ///< the placeholders of `path`, each described once
  std::vector<Parameter> query;
  nlohmann::json request = nullptr;  ///< schema of the JSON request body (null: none)
  bool request_required = true;
  std::vector<Reply> replies;
  bool websocket = false;            ///< an upgrade endpoint (the document describes it in prose)
  /// A POST that stores nothing (POST /api/validate): like a GET it needs no token. The gate
  /// reads this flag; the document says the same.
  bool read_only = false;

  Operation& on(http::Lane l) { lane = l; return *this; }
  Operation& stores_nothing() { read_only = true; return *this; }
  /// True when the gate asks for the token (with --token-file): a request that may change state.
  bool needs_token() const noexcept { return !read_only && method != "GET" && method != "HEAD"; }
  Operation& about(std::string text) { description = std::move(text); return *this; }
  Operation& param(std::string name, nlohmann::json schema, std::string text, bool required = false) {
    query.push_back({std::move(name), std::move(schema), std::move(text), required});
    return *this;
  }
  Operation& path_param(std::string name, nlohmann::json schema, std::string text) {
    path_params.push_back({std::move(name), std::move(schema), std::move(text), true});
    return *this;
  }
  Operation& takes(nlohmann::json schema, bool required = true) {
    request = std::move(schema);
    request_required = required;
    return *this;
  }
  Operation& returns(unsigned status, std::string text, nlohmann::json schema = nullptr,
                     std::string content_type = "application/json") {
    replies.push_back({status, std::move(text), std::move(schema), std::move(content_type)});
    return *this;
  }
  /// An error answer ({error, field}); an empty `text` takes the document's usual words for `status`.
  Operation& fails(unsigned status, std::string text = "");
};

/// Opens the application side of a WebSocket for a matched upgrade request; throws ApiError to refuse.
using StreamOpener =
    std::function<std::unique_ptr<http::Stream>(const http::Request& req, const http::PathParams& params)>;

class Routes {
 public:
  struct Group {
    std::string tag, description;
  };

  /// The routes added next belong to this resource group (the document's tag).
  void group(std::string tag, std::string description);
  /// Declares a route with its handler.
  void add(Operation op, http::Handler handler);
  /// Declares a WebSocket endpoint: `handler` answers a plain GET (426), `open` an upgrade.
  void add_stream(Operation op, http::Handler handler, StreamOpener open);
  /// Declares a component schema the operations refer to by ref(name). Declaring the same name
  /// twice is allowed only with the same schema.
  void schema(const std::string& name, nlohmann::json schema);
  /// A component schema made from state that a reload may change (the controller registry):
  /// `make` is called now and again by refresh_schemas().
  void schema(const std::string& name, std::function<nlohmann::json()> make);
  /// Makes the schemas declared with a function again (after plugins were loaded).
  void refresh_schemas();

  /// The operation a request's method and path match, or null (no route: 404/405).
  const Operation* find(const std::string& method, const std::string& path) const;

  const http::Router& router() const noexcept { return router_; }
  const std::vector<Operation>& operations() const noexcept { return operations_; }
  const std::vector<Group>& groups() const noexcept { return groups_; }
  const std::map<std::string, nlohmann::json>& schemas() const noexcept { return schemas_; }
  /// The opener of the WebSocket endpoint with this pattern, or null.
  const StreamOpener* opener(const std::string& pattern) const;

 private:
  http::Router router_;
  std::vector<Operation> operations_;
  std::vector<Group> groups_;
  std::vector<std::pair<std::string, StreamOpener>> openers_;
  std::map<std::string, nlohmann::json> schemas_;
  std::vector<std::pair<std::string, std::function<nlohmann::json()>>> made_;
  std::string current_tag_;
};

/// {"$ref": "#/components/schemas/<name>"}.
nlohmann::json ref(const std::string& name);
/// A JSON Schema written as JSON text in a declaration: schema(R"({"type": "integer", "minimum": 1})").
nlohmann::json schema(std::string_view json_text);

}  // namespace pealab::api

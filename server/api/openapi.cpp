#include "api/openapi.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <stdexcept>
#include <string>

namespace pealab::api {

using Json = nlohmann::json;

namespace {

// The words of the usual error answers; an operation's fails(status) without text takes these.
const std::map<unsigned, std::string>& usual_errors() {
  static const std::map<unsigned, std::string> m = {
      {400, "bad input: the error names the field and the allowed range"},
      {401, "missing or wrong token (with --token-file, a request that may change state needs "
            "Authorization: Bearer <token>)"},
      {403, "Origin not allowed (see --allow-origin)"},
      {404, "no such resource"},
      {409, "wrong state for this request"},
      {413, "request body over --max-body (1 MiB by default), or an answer over --max-response-values "
            "samples x channels"},
      {415, "a request body whose Content-Type is not application/json (field: Content-Type)"},
      {421, "the Host header does not name this server (DNS rebinding defence; see --allow-host)"},
      {429, "too many requests of this kind waiting"},
      {503, "busy: queue full, too many connections, the work pools full (Retry-After), or the database "
            "read-only or degraded (the error says why; see /api/health)"},
      {507, "the disk is full: nothing was stored (DELETE still works: the store keeps a reserve)"},
  };
  return m;
}

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

Json error_schema() {
  return {{"type", "object"},
          {"description", "Every error answer: a sentence, and the JSON path (or header) at fault."},
          {"required", {"error"}},
          {"additionalProperties", true},  // some carry context, e.g. a busy stage's {stage, run_id}
          {"properties",
           {{"error", {{"type", "string"}, {"description", "what is wrong, naming the allowed range"}}},
            {"field", {{"type", "string"}, {"description", "the JSON path of the field at fault, or the header"}}}}}};
}

Json parameter(const Parameter& p, const char* in) {
  Json o = {{"name", p.name}, {"in", in}, {"required", p.required || std::string(in) == "path"}, {"schema", p.schema}};
  if (!p.description.empty()) o["description"] = p.description;
  return o;
}

// "{id}" and "{index}" of "/api/studies/{id}/runs/{index}/rerun".
std::vector<std::string> placeholders(const std::string& path) {
  std::vector<std::string> out;
  for (std::size_t i = path.find('{'); i != std::string::npos; i = path.find('{', i + 1))
    out.push_back(path.substr(i + 1, path.find('}', i) - i - 1));
  return out;
}

void add_reply(Json& responses, unsigned status, const std::string& text, const Json& schema,
               const std::string& content_type) {
  Json& r = responses[std::to_string(status)];
  if (!r.contains("description")) {
    std::string d = text;
    if (d.empty()) {
      auto it = usual_errors().find(status);
      d = it != usual_errors().end() ? it->second : "answer " + std::to_string(status);
    }
    r["description"] = d;
  }
  if (!content_type.empty()) r["content"][content_type] = schema.is_null() ? Json::object() : Json{{"schema", schema}};
}

Json operation(const Operation& op) {
  Json o = {{"operationId", op.id}, {"summary", op.summary}};
  if (!op.tag.empty()) o["tags"] = {op.tag};
  std::string about = op.description;
  if (op.websocket)
    about += std::string(about.empty() ? "" : " ") +
             "A WebSocket endpoint: send GET with Upgrade: websocket (a plain GET is answered 426). "
             "The messages are described in the REST API reference (web/docs/reference/api.md).";
  if (!about.empty()) o["description"] = about;

  Json params = Json::array();
  const auto names = placeholders(op.path);
  for (const auto& n : names) {
    const Parameter* p = nullptr;
    for (const auto& q : op.path_params)
      if (q.name == n) p = &q;
    if (!p) throw std::logic_error(op.id + ": path placeholder {" + n + "} is not declared (path_param)");
    params.push_back(parameter(*p, "path"));
  }
  for (const auto& p : op.path_params)
    if (std::find(names.begin(), names.end(), p.name) == names.end())
      throw std::logic_error(op.id + ": path_param " + p.name + " is not in " + op.path);
  for (const auto& q : op.query) params.push_back(parameter(q, "query"));
  if (!params.empty()) o["parameters"] = params;

  if (!op.request.is_null())
    o["requestBody"] = {{"required", op.request_required}, {"content", {{"application/json", {{"schema", op.request}}}}}};

  Json responses = Json::object();
  for (const auto& r : op.replies) add_reply(responses, r.status, r.description, r.schema, r.content_type);
  // What the gate answers before any handler runs (api.cpp: Api::handle and Api::open_stream).
  const auto gate = [&](unsigned status) {
    if (!responses.contains(std::to_string(status))) add_reply(responses, status, "", ref("Error"), "application/json");
  };
  gate(421);
  if (op.method != "GET" || op.websocket) gate(403);  // the Origin rule
  if (op.needs_token() || op.websocket) gate(401);
  if (!op.request.is_null()) {
    gate(413);
    gate(415);
  }
  gate(503);
  // What the store answers when the disk is full: nothing new is stored (a DELETE still works).
  if (op.needs_token() && op.method != "DELETE") gate(507);
  o["responses"] = responses;
  // A token is needed only when the server was started with --token-file: then bearer, else nothing.
  o["security"] = op.needs_token() || op.websocket ? Json::array({{{"bearer", Json::array()}}, Json::object()}) : Json::array();
  return o;
}

}  // namespace

Json openapi_document(const Routes& routes, const std::string& version) {
  Json doc = {
      {"openapi", "3.0.3"},
      {"info",
       {{"title", "pealab lab server"},
        {"version", version},
        {"description",
         "REST and WebSocket API of pealab (the REST API reference, web/docs/reference/api.md, is the prose "
         "contract; this document is generated from the server's route declarations and field tables). Errors "
         "are {\"error\": sentence, \"field\": JSON path} with a 4xx or 5xx status. With --token-file, POST, "
         "PATCH and DELETE (and the WebSocket) need Authorization: Bearer <token>. Every request needs a Host "
         "header naming this server (127.0.0.1, localhost, [::1], the --listen host, --allow-origin hosts, "
         "--allow-host names): else 421."}}},
      {"servers", {{{"url", "/"}, {"description", "the server that serves this document"}}}},
  };
  Json tags = Json::array();
  for (const auto& g : routes.groups()) {
    Json t = {{"name", g.tag}};
    if (!g.description.empty()) t["description"] = g.description;
    tags.push_back(t);
  }
  doc["tags"] = tags;

  Json paths = Json::object();
  for (const auto& op : routes.operations()) paths[op.path][lower(op.method)] = operation(op);
  doc["paths"] = paths;

  Json schemas = Json::object();
  schemas["Error"] = error_schema();
  for (const auto& [name, s] : routes.schemas()) schemas[name] = s;
  doc["components"] = {{"securitySchemes", {{"bearer", {{"type", "http"}, {"scheme", "bearer"}}}}}, {"schemas", schemas}};
  return doc;
}

}  // namespace pealab::api

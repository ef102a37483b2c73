#include "api/api.hpp"
#include "api/docs_routes.hpp"

#include <openssl/crypto.h>

#include <algorithm>
#include <cctype>

#include "api/errors.hpp"
#include "api/openapi.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

std::string lower(std::string s) {
  for (auto& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

bool constant_time_equal(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;  // the length is no secret worth hiding
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;  // OpenSSL's, in time independent of the bytes
}

// "application/json", any case, parameters (charset) allowed.
bool is_json_media_type(std::string_view v) {
  v = v.substr(0, v.find(';'));
  while (!v.empty() && (v.back() == ' ' || v.back() == '\t')) v.remove_suffix(1);
  while (!v.empty() && (v.front() == ' ' || v.front() == '\t')) v.remove_prefix(1);
  return lower(std::string(v)) == "application/json";
}

bool is_mutating(const std::string& method) {
  return method == "POST" || method == "PATCH" || method == "DELETE" || method == "PUT";
}


const std::string* query_value(const Request& req, const std::string& key) {
  auto it = req.query.find(key);
  return it == req.query.end() ? nullptr : &it->second;
}

}  // namespace

std::string host_name(std::string_view a) {
  std::string h;
  if (!a.empty() && a.front() == '[') {
    const auto close = a.find(']');
    if (close == std::string_view::npos) return "";
    h = std::string(a.substr(0, close + 1));
    a.remove_prefix(close + 1);
    if (!a.empty() && a.front() != ':') return "";
  } else {
    const auto colon = a.find(':');
    h = std::string(a.substr(0, colon));
    a.remove_prefix(colon == std::string_view::npos ? a.size() : colon);
  }
  if (!a.empty()) {  // ":port"
    a.remove_prefix(1);
    for (char c : a)
      if (!std::isdigit(static_cast<unsigned char>(c))) return "";
  }
  h = lower(h);
  if (!h.empty() && h.back() == '.') h.pop_back();
  for (char c : h)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '-' || c == '_' || c == '[' || c == ']' ||
          c == ':'))
      return "";
  return h;
}

Api::Api(const ApiOptions& options, Routes routes)
    : token_(options.token),
      allow_origins_(options.allow_origins),
      static_files_(options.web_root),
      routes_(std::move(routes)) {
  // This document, served from the route table it describes.
  routes_.group("system", "");
  routes_.add(Operation("GET", "/api/openapi.json", "getOpenApi", "this document")
          .returns(200, "OpenAPI 3 document", schema(R"({"type": "object"})")).on(http::Lane::kInline),
              [this](const Request&, const http::PathParams&, http::Respond respond) {
                std::shared_ptr<const std::string> text;
                {
                  std::lock_guard lock(openapi_mutex_);
                  text = openapi_text_;
                }
                Response r;
                r.body = *text;
                respond(std::move(r));
              });
  openapi_text_ = std::make_shared<const std::string>(openapi_document(routes_, PEALAB_VERSION).dump());

  hosts_ = {"127.0.0.1", "localhost", "[::1]"};
  const auto add_host = [this](const std::string& h) {
    if (!h.empty() && std::find(hosts_.begin(), hosts_.end(), h) == hosts_.end()) hosts_.push_back(h);
  };
  for (const auto& h : options.allow_hosts) {
    // A bare IPv6 address ("::1") is spelled [::1] in a Host header.
    add_host(h.find(':') != std::string::npos && h.front() != '[' ? host_name("[" + h + "]") : host_name(h));
  }
  for (const auto& o : options.allow_origins) {
    const auto scheme = o.find("://");
    std::string_view rest(o);
    if (scheme != std::string::npos) rest.remove_prefix(scheme + 3);
    rest = rest.substr(0, rest.find('/'));
    add_host(host_name(rest));
  }

}

// ---- security ---------------------------------------------------------------------------------

bool Api::authorized(const Request& req, bool allow_query_token) const {
  if (token_.empty()) return true;
  const std::string& h = req.authorization;
  if (h.size() > 7 && lower(h.substr(0, 7)) == "bearer ") {
    std::string t = h.substr(7);
    t.erase(0, t.find_first_not_of(' '));
    if (constant_time_equal(t, token_)) return true;
  }
  if (allow_query_token) {
    if (const std::string* t = query_value(req, "token"); t && constant_time_equal(*t, token_)) return true;
  }
  return false;
}

bool Api::cross_origin_allowed(const Request& req) const {
  std::string o = lower(req.origin);
  while (!o.empty() && o.back() == '/') o.pop_back();
  for (auto a : allow_origins_) {
    a = lower(a);
    while (!a.empty() && a.back() == '/') a.pop_back();
    if (a == o) return true;
  }
  return false;
}

bool Api::origin_allowed(const Request& req) const {
  if (!req.has_origin) return true;  // not a browser (curl, Python): nothing to check
  const std::string o = lower(req.origin);
  if (!req.host.empty() && (o == "http://" + lower(req.host) || o == "https://" + lower(req.host))) return true;
  return cross_origin_allowed(req);
}

std::optional<Response> Api::check_host(const Request& req) const {
  // RFC 9112 §3.2: a request with more than one Host field is a 400 (a proxy and we could
  // disagree on which one counts).
  if (req.host_headers > 1)
    return Response::error(400, "more than one Host header (" + std::to_string(req.host_headers) + ")", "Host");
  if (req.host.empty()) {
    if (req.version < 11) return std::nullopt;  // HTTP/1.0 has no Host: not a browser
    return Response::error(400, "missing Host header (required by HTTP/1.1)");
  }
  const std::string h = host_name(req.host);
  if (!h.empty() && std::find(hosts_.begin(), hosts_.end(), h) != hosts_.end()) return std::nullopt;
  return Response::error(421, "host '" + req.host +
                                  "' is not this server's (use 127.0.0.1, localhost or the --listen host; "
                                  "see --allow-host)");
}

http::StreamOpening Api::open_stream(const Request& req) const {
  http::StreamOpening out;
  if (auto refusal = check_host(req)) {
    out.refusal = std::move(refusal);
    return out;
  }
  const http::Route* route = nullptr;
  http::PathParams params;
  const StreamOpener* open = nullptr;
  if (router().match("GET", req.path, route, params) == http::Router::Match::kFound)
    open = routes_.opener(route->pattern);
  if (!open) {
    out.refusal = Response::error(404, "no WebSocket endpoint at " + req.path);
    return out;
  }
  if (!origin_allowed(req)) {
    out.refusal = Response::error(403, "origin '" + req.origin + "' is not allowed (see --allow-origin)");
    return out;
  }
  if (!authorized(req, true)) {
    auto res = Response::error(401, "this server needs a token: Authorization: Bearer <token> or ?token=<token>");
    res.headers.emplace_back("WWW-Authenticate", "Bearer");
    out.refusal = std::move(res);
    return out;
  }
  try {
    out.stream = (*open)(req, params);
  } catch (...) {
    out.refusal = error_response(std::current_exception());
  }
  return out;
}

http::Lane Api::lane(const Request& req) const {
  if (req.websocket) return http::Lane::kLight;  // check_websocket looks the run up
  const bool api = req.path == "/api" || req.path.rfind("/api/", 0) == 0;
  if (!api || req.method == "OPTIONS") return http::Lane::kInline;  // static files, preflight
  const http::Route* route = nullptr;
  http::PathParams params;
  if (router().match(req.method, req.path, route, params) != http::Router::Match::kFound)
    return http::Lane::kInline;  // 404 / 405
  return route->lane;
}

void Api::refresh_document() {
  std::lock_guard lock(openapi_mutex_);  // also keeps two refreshes apart
  routes_.refresh_schemas();
  openapi_text_ = std::make_shared<const std::string>(openapi_document(routes_, PEALAB_VERSION).dump());
}

void Api::handle(const Request& req, http::Respond respond) const {
  // DNS rebinding: a page of evil.example that resolves to 127.0.0.1 sends Host: evil.example.
  if (auto refusal = check_host(req)) return respond(std::move(*refusal));
  // Cross-origin callers on the allow list get CORS headers on every answer.
  http::Respond answer = respond;
  if (req.has_origin && cross_origin_allowed(req)) {
    answer = [respond, origin = req.origin](Response r) {
      r.headers.emplace_back("Access-Control-Allow-Origin", origin);
      r.headers.emplace_back("Vary", "Origin");
      respond(std::move(r));
    };
  }
  if (req.method == "OPTIONS") {  // CORS preflight
    Response r;
    r.status = 204;
    r.content_type.clear();
    if (req.has_origin && cross_origin_allowed(req)) {
      r.headers.emplace_back("Access-Control-Allow-Methods", "GET, POST, PATCH, DELETE, OPTIONS");
      r.headers.emplace_back("Access-Control-Allow-Headers", "Authorization, Content-Type");
      r.headers.emplace_back("Access-Control-Max-Age", "600");
    }
    return answer(std::move(r));
  }
  const bool api = req.path == "/api" || req.path.rfind("/api/", 0) == 0;
  if (!api) {
    if (req.method != "GET" && req.method != "HEAD") {
      auto r = Response::error(405, req.method + " is not allowed on static files");
      r.headers.emplace_back("Allow", "GET, HEAD");
      return answer(std::move(r));
    }
    return answer(is_docs_path(req.path) ? docs_response(static_files_, req.path) : static_files_.serve(req.path));
  }
  if (is_mutating(req.method)) {
    if (!origin_allowed(req))
      return answer(Response::error(403, "origin '" + req.origin + "' is not allowed (see --allow-origin)"));
    // A route declared stores_nothing() (POST /api/validate) needs no token, like a GET; the
    // Origin rule above still holds. An unknown route asks for the token before its 404.
    const Operation* op = routes_.find(req.method, req.path);
    if ((!op || op->needs_token()) && !authorized(req, false)) {
      auto r = Response::error(401, "this server needs a token: send Authorization: Bearer <token>");
      r.headers.emplace_back("WWW-Authenticate", "Bearer");
      return answer(std::move(r));
    }
  }
  if ((req.method == "POST" || req.method == "PATCH" || req.method == "PUT") && !req.body.empty() &&
      !is_json_media_type(req.content_type)) {
    // JSON only: also what keeps an HTML form of another site from posting here (a form cannot
    // send application/json without a CORS preflight).
    return answer(Response::error(415,
                                  "send the body as Content-Type: application/json (got " +
                                      (req.content_type.empty() ? std::string("none") : "'" + req.content_type + "'") +
                                      ")",
                                  "Content-Type"));
  }
  routes_.router().dispatch(req, std::move(answer));
}

}  // namespace pealab::api

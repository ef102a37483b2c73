#include "api/api.hpp"
#include "api/docs_routes.hpp"
#include "api/studies_routes.hpp"
#include "api/tune_routes.hpp"
#include "api/frf_route.hpp"

#include <boost/version.hpp>
#include <sqlite3.h>

#include <algorithm>
#include <cctype>
#include <charconv>

#include "api/openapi.hpp"
#include "control/controller.hpp"
#include "db/sqlite.hpp"
#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"
#include "json/experiment_schema.hpp"
#include "json/json_body.hpp"
#include "plant/pea_stage.hpp"
#include "presets/presets.hpp"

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
  unsigned char diff = 0;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i]);
  return diff == 0;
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

Response error_response(std::exception_ptr error) {
  Response res;
  try {
    std::rethrow_exception(error);
  } catch (const ApiError& e) {
    res = Response::error(e.status(), e.what(), e.field());
    if (e.status() == 503) res.headers.emplace_back("Retry-After", "1");
  } catch (const json::ConfigError& e) {
    res = Response::error(400, e.what(), e.field());
  } catch (const db::DiskFull& e) {  // nothing new fits; deletes and final states still do
    res = Response::error(507, e.what());
  } catch (const db::Unavailable& e) {  // read-only, degraded: say why, not a 500
    res = Response::error(503, e.what());
  } catch (const db::CorruptTrace& e) {  // never served silently
    res = Response::error(500, e.what());
  } catch (const db::DbError& e) {
    if ((e.code() & 0xff) == SQLITE_FULL)  // nothing was stored; deletes still work (the reserve)
      res = Response::error(507, std::string("the disk is full, nothing was stored (delete runs to make room): ") + e.what());
    else
      res = Response::error(500, std::string("database error: ") + e.what());
  } catch (const runs::QueueFull& e) {
    res = Response::error(503, e.what());
    res.headers.emplace_back("Retry-After", "5");
  } catch (const std::exception& e) {
    res = Response::error(500, std::string("internal error: ") + e.what());
  } catch (...) {  // e.g. a plugin's `throw 42` that reached a handler: an answer, never std::terminate
    res = Response::error(500, "internal error: an exception that is not a std::exception");
  }
  return res;
}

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

std::int64_t parse_id(const std::string& segment, const char* what) {
  std::int64_t id = 0;
  const auto res = std::from_chars(segment.data(), segment.data() + segment.size(), id);
  if (segment.empty() || res.ec != std::errc() || res.ptr != segment.data() + segment.size() || id <= 0 ||
      segment[0] == '+' || segment[0] == '0')
    throw ApiError(404, std::string("no ") + what + " '" + segment + "'");
  return id;
}

Api::Api(db::RunStore& store, runs::RunManager& runs, ApiOptions options)
    : store_(store), runs_(runs), options_(std::move(options)), static_files_(options_.web_root) {
  Json doc = Json::parse(openapi_document());
  doc["info"]["version"] = PEALAB_VERSION;
  // Generated from the experiment field table (and the registry's controller types, plugins
  // included): the document's `Experiment` component cannot drift from what the server parses.
  doc["components"]["schemas"]["Experiment"] = json::experiment_openapi_schema();
  openapi_text_ = doc.dump();

  hosts_ = {"127.0.0.1", "localhost", "[::1]"};
  const auto add_host = [this](const std::string& h) {
    if (!h.empty() && std::find(hosts_.begin(), hosts_.end(), h) == hosts_.end()) hosts_.push_back(h);
  };
  for (const auto& h : options_.allow_hosts) {
    // A bare IPv6 address ("::1") is spelled [::1] in a Host header.
    add_host(h.find(':') != std::string::npos && h.front() != '[' ? host_name("[" + h + "]") : host_name(h));
  }
  for (const auto& o : options_.allow_origins) {
    const auto scheme = o.find("://");
    std::string_view rest(o);
    if (scheme != std::string::npos) rest.remove_prefix(scheme + 3);
    rest = rest.substr(0, rest.find('/'));
    add_host(host_name(rest));
  }

  auto& r = router_;
  const auto id_of = [](const http::PathParams& p) { return parse_id(p.at("id")); };
  // Lanes (http::Lane): answers from memory run inline on the network thread; database work on
  // the small-work pool; traces and comparisons on the large-answer pool.
  constexpr auto kInline = http::Lane::kInline, kHeavy = http::Lane::kHeavy;
  r.add("GET", "/api/health", sync([this](const Request&, const http::PathParams&) { return health(); }), kInline);
  r.add("GET", "/api/version", sync([this](const Request&, const http::PathParams&) { return version(); }), kInline);
  r.add("GET", "/api/controllers", sync([this](const Request&, const http::PathParams&) { return controllers(); }),
        kInline);
  r.add("GET", "/api/plant", sync([this](const Request&, const http::PathParams&) { return plant(); }), kInline);
  r.add("GET", "/api/presets", sync([this](const Request&, const http::PathParams&) { return presets(); }), kInline);
  r.add("GET", "/api/openapi.json", sync([this](const Request&, const http::PathParams&) { return openapi(); }),
        kInline);
  r.add("GET", "/api/schema", sync([](const Request&, const http::PathParams&) {
    return Response::json(200, json::schema_json());
  }), kInline);
  r.add("POST", "/api/runs", sync([this](const Request& q, const http::PathParams&) { return create_run(q); }));
  r.add("GET", "/api/runs", sync([this](const Request& q, const http::PathParams&) { return list_runs(q); }));
  r.add("GET", "/api/runs/{id}", sync([this, id_of](const Request&, const http::PathParams& p) { return get_run(id_of(p)); }));
  r.add("DELETE", "/api/runs/{id}",
        sync([this, id_of](const Request&, const http::PathParams& p) { return delete_run(id_of(p)); }));
  r.add("POST", "/api/runs/{id}/stop",
        sync([this, id_of](const Request&, const http::PathParams& p) { return stop_run(id_of(p)); }));
  r.add("PATCH", "/api/runs/{id}/params", [this, id_of](const Request& q, const http::PathParams& p, http::Respond respond) {
    std::int64_t id = 0;
    try {
      id = id_of(p);
    } catch (const ApiError& e) {
      return respond(Response::error(e.status(), e.what(), e.field()));
    }
    patch_params(id, q, std::move(respond));
  });
  r.add("GET", "/api/runs/{id}/events",
        sync([this, id_of](const Request& q, const http::PathParams& p) { return events(id_of(p), q); }));
  r.add("GET", "/api/limits", sync([this](const Request&, const http::PathParams&) { return limits(); }));
  r.add("GET", "/api/runs/{id}/trace",
        sync([this, id_of](const Request& q, const http::PathParams& p) { return trace(id_of(p), q); }), kHeavy);
  r.add("GET", "/api/runs/{id}/stream", sync([](const Request&, const http::PathParams&) -> Response {
          auto res = Response::error(426, "this endpoint is a WebSocket: send an Upgrade: websocket request");
          res.headers.emplace_back("Upgrade", "websocket");
          return res;
        }), kInline);
  r.add("GET", "/api/compare", sync([this](const Request& q, const http::PathParams&) { return compare(q); }), kHeavy);
  // Stages: registry state is in memory; an e-stop may command idle stages over their links.
  r.add("GET", "/api/stages", sync([this](const Request&, const http::PathParams&) { return stages(); }), kInline);
  r.add("POST", "/api/estop", sync([this](const Request&, const http::PathParams&) { return estop(); }));
  r.add("POST", "/api/estop/reset", sync([this](const Request& q, const http::PathParams&) { return estop_reset(q); }));
  r.add("POST", "/api/suites/paper", sync([this](const Request& q, const http::PathParams&) { return create_suite(q); }));
  r.add("GET", "/api/suites/{id}", sync([this](const Request&, const http::PathParams& p) {
          return get_suite(parse_id(p.at("id"), "suite"));
        }));
  // The daily workflow (workflow_routes.cpp).
  r.add("POST", "/api/validate", sync([this](const Request& q, const http::PathParams&) { return validate(q); }));
  r.add("GET", "/api/gain-presets", sync([this](const Request&, const http::PathParams&) { return list_gain_presets(); }));
  r.add("POST", "/api/gain-presets", sync([this](const Request& q, const http::PathParams&) { return save_gain_preset(q); }));
  r.add("DELETE", "/api/gain-presets/{name}",
        sync([this](const Request&, const http::PathParams& p) { return delete_gain_preset(p.at("name")); }));
  r.add("GET", "/api/suites", sync([this](const Request&, const http::PathParams&) { return list_suites(); }));
  r.add("DELETE", "/api/suites/{id}", sync([this](const Request&, const http::PathParams& p) {
          return delete_suite(parse_id(p.at("id"), "suite"));
        }));
  add_frf_route(r, *this);
  if (!options_.db_path.empty()) {
    studies_ = std::make_shared<studies::StudyManager>(store_, runs_, options_.db_path, studies::StudyManager::Options{});
    add_study_routes(r, *studies_, options_.limits);
    tune_ = std::make_shared<studies::TuneManager>(store_, runs_, options_.db_path, studies::TuneManager::Options{});
    add_tune_routes(r, *tune_);
  }
}

// ---- security ---------------------------------------------------------------------------------

bool Api::authorized(const Request& req, bool allow_query_token) const {
  if (options_.token.empty()) return true;
  const std::string& h = req.authorization;
  if (h.size() > 7 && lower(h.substr(0, 7)) == "bearer ") {
    std::string t = h.substr(7);
    t.erase(0, t.find_first_not_of(' '));
    if (constant_time_equal(t, options_.token)) return true;
  }
  if (allow_query_token) {
    if (const std::string* t = query_value(req, "token"); t && constant_time_equal(*t, options_.token)) return true;
  }
  return false;
}

bool Api::cross_origin_allowed(const Request& req) const {
  std::string o = lower(req.origin);
  while (!o.empty() && o.back() == '/') o.pop_back();
  for (auto a : options_.allow_origins) {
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

std::optional<Response> Api::check_websocket(const Request& req, std::int64_t& run_id) const {
  if (auto refusal = check_host(req)) return refusal;
  const http::Route* route = nullptr;
  http::PathParams params;
  if (router_.match("GET", req.path, route, params) != http::Router::Match::kFound ||
      route->pattern != "/api/runs/{id}/stream")
    return Response::error(404, "no WebSocket endpoint at " + req.path);
  if (!origin_allowed(req))
    return Response::error(403, "origin '" + req.origin + "' is not allowed (see --allow-origin)");
  if (!authorized(req, true)) {
    auto res = Response::error(401, "this server needs a token: Authorization: Bearer <token> or ?token=<token>");
    res.headers.emplace_back("WWW-Authenticate", "Bearer");
    return res;
  }
  try {
    run_id = parse_id(params.at("id"));
    if (!store_.get_run(run_id)) return Response::error(404, "no run " + std::to_string(run_id));
  } catch (const ApiError& e) {
    return Response::error(e.status(), e.what(), e.field());
  }
  return std::nullopt;
}

http::Lane Api::lane(const Request& req) const {
  if (req.websocket) return http::Lane::kLight;  // check_websocket looks the run up
  const bool api = req.path == "/api" || req.path.rfind("/api/", 0) == 0;
  if (!api || req.method == "OPTIONS") return http::Lane::kInline;  // static files, preflight
  const http::Route* route = nullptr;
  http::PathParams params;
  if (router_.match(req.method, req.path, route, params) != http::Router::Match::kFound)
    return http::Lane::kInline;  // 404 / 405
  return route->lane;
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
  // POST /api/validate stores nothing: like a GET it needs no token (the Origin rule still holds).
  const bool read_only_post = req.method == "POST" && req.path == "/api/validate";
  if (is_mutating(req.method)) {
    if (!origin_allowed(req))
      return answer(Response::error(403, "origin '" + req.origin + "' is not allowed (see --allow-origin)"));
    if (!read_only_post && !authorized(req, false)) {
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
  router_.dispatch(req, std::move(answer));
}

// ---- system -----------------------------------------------------------------------------------

Response Api::health() const {
  const auto c = runs_.counts();
  const db::StoreHealth h = store_.health();
  Json storage = {{"status", h.status}, {"db_bytes", h.db_bytes}, {"wal_bytes", h.wal_bytes},
                  {"reserve_bytes", h.reserve_bytes}, {"min_free_bytes", h.min_free_bytes},
                  {"accepts_work", h.accepts_work},
                  {"free_bytes", h.free_bytes ? Json(*h.free_bytes) : Json(nullptr)}};
  if (h.integrity.every_s > 0)
    storage["integrity"] = {{"ok", h.integrity.ok}, {"every_s", h.integrity.every_s}, {"took_s", h.integrity.took_s},
                            {"checked_at", h.integrity.checked_at ? Json(*h.integrity.checked_at) : Json(nullptr)},
                            {"report", h.integrity.report}};
  Json out = {{"ok", h.status == "ok"}, {"status", h.status == "ok" ? "ok" : "degraded"}, {"queued", c.queued},
              {"running", c.running}, {"storage", std::move(storage)}};
  // Loud: a store that cannot write says so (the answer stays 200: the server itself is up).
  if (h.status != "ok") out["reason"] = h.reason;
  return Response::json(200, out);
}

Response Api::version() const {
  const std::string boost = std::to_string(BOOST_VERSION / 100000) + "." + std::to_string(BOOST_VERSION / 100 % 1000);
  return Response::json(200, {{"version", PEALAB_VERSION}, {"sqlite", sqlite3_libversion()}, {"boost", boost},
                              {"schema", db::RunStore::latest_schema_version()}});
}

Response Api::controllers() const {
  Json out = Json::array();
  for (const auto& info : controller_registry()) {
    Json defaults = Json::object();
    for (const auto& s : info.schema) defaults[std::string(s.name)] = s.default_value;
    Json internals = Json::array();
    for (const auto& s : info.signals) internals.push_back(std::string(s.name));
    Json tuning = Json::array();
    for (const auto& d : info.tuning) tuning.push_back({{"name", d.name}, {"lo", d.lo}, {"hi", d.hi}, {"log", d.log}});
    Json plugin = nullptr;
    if (!info.plugin_file.empty()) plugin = {{"file", info.plugin_file}, {"sha256", info.plugin_sha256}};
    out.push_back({{"type", info.type}, {"label", info.label}, {"description", info.description},
                   {"params", json::to_json(info.schema)}, {"internals", internals},
                   {"signals", json::to_json(info.signals)}, {"defaults", defaults},
                   {"presets", presets::presets_json(info.type)}, {"tuning", tuning}, {"plugin", plugin}});
  }
  return Response::json(200, out);
}

Response Api::plant() const {
  Json defaults = Json::object();
  for (const auto& s : PeaStage::schema()) defaults[std::string(s.name)] = s.default_value;
  return Response::json(200, {{"params", json::to_json(PeaStage::schema())},
                              {"defaults", defaults},
                              {"variants", json::stage_variants_json()}});
}

Response Api::presets() const {
  Json out = Json::array();
  for (const auto& s : paper_scenarios())
    out.push_back({{"id", s.id}, {"title", s.title}, {"label", s.label}, {"experiment", json::to_json(s.config)}});
  return Response::json(200, out);
}

Response Api::stages() const {
  if (!runs_.stages()) return Response::json(200, {{"stages", Json::array()}, {"estops", Json::array()}});
  return Response::json(200, runs_.stages()->to_json());
}

Response Api::estop() const {
  // Stage runs fault and ramp at their next sample; idle stages get safe_u; stored as events.
  return Response::json(200, runs_.estop("POST /api/estop"));
}

Response Api::estop_reset(const Request& req) const {
  // Optional body {"stage": NAME}: one stage; without it every latched stage.
  std::string stage;
  if (!req.body.empty()) {
    const Json body = json::parse_body(req.body);
    if (!body.is_object()) throw json::ConfigError("", "expected an object, e.g. {\"stage\": \"bench-1\"} (or no body)");
    for (auto it = body.begin(); it != body.end(); ++it)
      if (it.key() != "stage") throw json::ConfigError(it.key(), "unknown field (allowed: stage)");
    if (auto it = body.find("stage"); it != body.end() && !it->is_null()) {
      if (!it->is_string() || it->get<std::string>().empty())
        throw json::ConfigError("stage", "expected a stage name (a string)");
      stage = it->get<std::string>();
    }
  }
  auto [out, released] = runs_.reset_estop(stage);
  // 409 when a stage asked for stays latched: its far side still reports a fault, or cannot say.
  return Response::json(released ? 200 : 409, out);
}

Response Api::openapi() const {
  Response r;
  r.body = openapi_text_;
  return r;
}

}  // namespace pealab::api

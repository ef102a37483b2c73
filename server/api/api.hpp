#pragma once
// The REST API as the network side sees it (http::Service): the security gate in front of the
// route table. The gate checks every request's Host (DNS rebinding), the Origin of mutating
// requests and WebSockets, the token, the body's media type, and answers CORS preflights; then
// the router dispatches to the routes each resource declared (api/routes.hpp), or the web UI's
// static files are served. The API document is generated from the same route table and served
// at /api/openapi.json. No sockets here (server/http has them), so every handler is testable by
// building a Request.
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "api/options.hpp"
#include "api/route_table.hpp"
#include "api/static_files.hpp"
#include "http/message.hpp"
#include "http/router.hpp"
#include "http/service.hpp"

namespace pealab::api {

class Api final : public http::Service {
 public:
  /// The gate with `options` (token, origins, hosts, web root) in front of `routes`.
  Api(const ApiOptions& options, Routes routes);

  /// Answers one request (exactly one call of `respond`, maybe from another thread).
  void handle(const http::Request& req, http::Respond respond) const override;
  /// Where `req` should be handled (HttpSession posts kLight/kHeavy to its pools).
  http::Lane lane(const http::Request& req) const override;
  /// A WebSocket upgrade of `req`: the refusal (400, 401, 403, 404, 421), or its stream.
  http::StreamOpening open_stream(const http::Request& req) const override;

  /// Makes the API document again (after a reload loaded plugins: the experiment schema lists
  /// every controller type). Thread-safe against requests for it.
  void refresh_document();

  const http::Router& router() const noexcept { return routes_.router(); }
  const Routes& routes() const noexcept { return routes_; }

 private:
  bool authorized(const http::Request& req, bool allow_query_token) const;
  bool origin_allowed(const http::Request& req) const;
  /// The refusal of a request whose Host header is missing (400) or not one of ours (421).
  std::optional<http::Response> check_host(const http::Request& req) const;
  bool cross_origin_allowed(const http::Request& req) const;

  std::string token_;
  std::vector<std::string> allow_origins_;
  std::vector<std::string> hosts_;  ///< accepted Host names (lower case, no port, IPv6 in [])
  StaticFiles static_files_;
  Routes routes_;
  mutable std::mutex openapi_mutex_;
  std::shared_ptr<const std::string> openapi_text_;  // under openapi_mutex_; replaced whole
};

/// The host name of a Host header or an origin's authority ("Example:80" -> "example",
/// "[::1]:8080" -> "[::1]"), lower case, without a trailing dot; empty when malformed.
std::string host_name(std::string_view authority);

}  // namespace pealab::api

#pragma once
// The HTTP request and response as the router and the REST handlers see them: plain structs,
// no sockets, so every handler is testable by building a Request and reading the Response.
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

namespace pealab::http {

struct Request {
  std::string method = "GET";  ///< upper case: GET POST PATCH DELETE ...
  std::string target = "/";    ///< as received: path plus query
  std::string path = "/";      ///< percent-decoded path
  std::map<std::string, std::string> query;  ///< decoded query parameters (last one wins)
  std::string body;
  // Headers the API looks at (empty when absent).
  std::string authorization, origin, host, content_type;
  bool has_origin = false;
  unsigned host_headers = 1;  ///< how many Host fields the request had (more than one: 400)
  unsigned version = 11;   ///< HTTP version x 10 (10: HTTP/1.0, 11: HTTP/1.1)
  bool websocket = false;  ///< an Upgrade: websocket request
};

struct Response {
  unsigned status = 200;
  std::string content_type = "application/json";
  std::string body;
  std::vector<std::pair<std::string, std::string>> headers;

  /// A JSON body.
  static Response json(unsigned status, const nlohmann::json& body);
  /// {"error": message, "field": field} (field omitted when empty).
  static Response error(unsigned status, const std::string& message, const std::string& field = "");
};

/// Handlers answer through this callback, exactly once, from any thread.
using Respond = std::function<void(Response)>;

/// Splits a target into a decoded path and query map. False for a malformed target.
bool parse_target(const std::string& target, std::string& path, std::map<std::string, std::string>& query);
/// Percent-decoding ('+' as space when `plus_is_space`). False on a bad escape or a NUL byte.
bool percent_decode(std::string_view in, std::string& out, bool plus_is_space);

}  // namespace pealab::http

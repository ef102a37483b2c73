#pragma once
// The REST API of server/API.md as a function from Request to Response: the route table, the
// security checks (token for mutating requests, Origin), the JSON views of runs, traces,
// comparisons and suites, and the static files of the web UI. No sockets here (server/http has
// them), so every handler is testable by building a Request.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "api/static_files.hpp"
#include "api/trace_table.hpp"
#include "db/run_store.hpp"
#include "http/message.hpp"
#include "http/router.hpp"
#include "json/experiment_json.hpp"
#include "runs/run_manager.hpp"

namespace pealab::api {

/// A refusal with its HTTP status and (maybe) the JSON path at fault.
class ApiError : public std::runtime_error {
 public:
  ApiError(unsigned status, const std::string& message, std::string field = "")
      : std::runtime_error(message), status_(status), field_(std::move(field)) {}
  unsigned status() const noexcept { return status_; }
  const std::string& field() const noexcept { return field_; }

 private:
  unsigned status_;
  std::string field_;
};

struct ApiOptions {
  std::string token;                       ///< empty: no authentication
  std::vector<std::string> allow_origins;  ///< besides the server's own origin
  std::string web_root = "web";
  json::ParseLimits limits;                ///< duration x rate of one run
  std::size_t max_compare = 20;            ///< runs in one /api/compare
};

class Api {
 public:
  Api(db::RunStore& store, runs::RunManager& runs, ApiOptions options);

  /// Answers one request (exactly one call of `respond`, maybe from another thread).
  void handle(const http::Request& req, http::Respond respond) const;

  /// For a WebSocket upgrade of `req`: the refusal (401, 403, 404), or nullopt and the run id.
  std::optional<http::Response> check_websocket(const http::Request& req, std::int64_t& run_id) const;

  const http::Router& router() const noexcept { return router_; }
  db::RunStore& store() const noexcept { return store_; }
  runs::RunManager& runs() const noexcept { return runs_; }

  // Views shared with the WebSocket stream.
  /// A run summary (API.md "Run summary"), with live progress while it runs.
  nlohmann::json summary(const db::RunRow& row) const;
  /// Stored samples [from, to] (run time) of a finished run, `names` validated ("t" first).
  TraceTable stored_trace(std::int64_t id, const std::vector<std::string>& names, std::optional<double> from,
                          std::optional<double> to) const;
  /// Samples [begin, end) of a live run's published rows.
  static TraceTable live_rows(const runs::LiveRun& run, const std::vector<std::string>& names, std::size_t begin,
                              std::size_t end);
  /// Channel names a run records (stored, live, or from its controller's registry entry).
  std::vector<std::string> channel_names(const db::RunRow& row) const;

 private:
  bool authorized(const http::Request& req, bool allow_query_token) const;
  bool origin_allowed(const http::Request& req) const;
  bool cross_origin_allowed(const http::Request& req) const;

  // Handlers (API.md, in its order).
  http::Response health() const;
  http::Response version() const;
  http::Response controllers() const;
  http::Response plant() const;
  http::Response presets() const;
  http::Response openapi() const;
  http::Response create_run(const http::Request& req) const;
  http::Response list_runs(const http::Request& req) const;
  http::Response get_run(std::int64_t id) const;
  http::Response delete_run(std::int64_t id) const;
  http::Response stop_run(std::int64_t id) const;
  void patch_params(std::int64_t id, const http::Request& req, http::Respond respond) const;
  http::Response trace(std::int64_t id, const http::Request& req) const;
  http::Response compare(const http::Request& req) const;
  http::Response create_suite(const http::Request& req) const;
  http::Response get_suite(std::int64_t id) const;

  nlohmann::json detail(const db::RunRow& row, bool with_events) const;
  /// A finished run's trace or a running run's published samples, windowed.
  TraceTable window(const db::RunRow& row, const std::vector<std::string>& names, std::optional<double> from,
                    std::optional<double> to) const;

  db::RunStore& store_;
  runs::RunManager& runs_;
  ApiOptions options_;
  StaticFiles static_files_;
  http::Router router_;
  std::string openapi_text_;
};

/// Parses a run id path segment (digits only); throws ApiError 404 otherwise.
std::int64_t parse_id(const std::string& segment, const char* what = "run");

}  // namespace pealab::api

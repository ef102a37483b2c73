#pragma once
// The REST API of web/docs/reference/api.md as a function from Request to Response: the route table, the
// security checks (token for mutating requests, Origin), the JSON views of runs, traces,
// comparisons and suites, and the static files of the web UI. No sockets here (server/http has
// them), so every handler is testable by building a Request.
#include <atomic>
#include <cstdint>
#include <exception>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "api/static_files.hpp"
#include "api/submission.hpp"
#include "api/trace_table.hpp"
#include "db/run_store.hpp"
#include "http/message.hpp"
#include "http/router.hpp"
#include "json/experiment_json.hpp"
#include "runs/run_manager.hpp"

namespace pealab::studies {
class StudyManager;
class TuneManager;
}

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
  /// Host header names accepted besides 127.0.0.1, localhost, [::1] and the hosts of
  /// allow_origins (e.g. the --listen host); any port. Others get 421 (DNS rebinding).
  std::vector<std::string> allow_hosts;
  std::string web_root = "web";
  json::ParseLimits limits;                ///< duration x rate of one run
  std::size_t max_compare = 20;            ///< runs in one /api/compare
  /// Largest samples x channels of one trace or compare answer (413 beyond: they are built in
  /// memory, ~8-20 bytes a value); `pealab serve --max-response-values`.
  double max_response_values = 10e6;
  /// Answers that read more samples x channels than this are "large": at most
  /// `max_large_responses` are built at once, others get 503 with Retry-After.
  double large_response_values = 1e6;
  int max_large_responses = 2;
  /// Wall time of one realtime run (s): (settle + duration) beyond is a 400 naming `duration`.
  double max_realtime_s = 3600;
  /// Events a run detail carries (the latest; older ones via /api/runs/{id}/events).
  std::int64_t detail_events = 100;
  /// param/warning events stored per run (RunStore::Options::max_events), for /api/limits.
  std::int64_t max_events = 1000;
  /// The database file the RunStore opened: /api/studies keeps its studies there (no studies
  /// routes when empty).
  std::string db_path;
};

class Api {
 public:
  Api(db::RunStore& store, runs::RunManager& runs, ApiOptions options);

  /// Answers one request (exactly one call of `respond`, maybe from another thread).
  void handle(const http::Request& req, http::Respond respond) const;

  /// Where `req` should be handled (HttpSession posts kLight/kHeavy to its pools).
  http::Lane lane(const http::Request& req) const;

  /// For a WebSocket upgrade of `req`: the refusal (401, 403, 404), or nullopt and the run id.
  std::optional<http::Response> check_websocket(const http::Request& req, std::int64_t& run_id) const;

  const http::Router& router() const noexcept { return router_; }
  db::RunStore& store() const noexcept { return store_; }
  runs::RunManager& runs() const noexcept { return runs_; }

  // Views shared with the WebSocket stream.
  /// A run summary (api.md "Run summary"), with live progress while it runs.
  nlohmann::json summary(const db::RunRow& row) const;
  /// Called with the rows and channels of a window once its time column is known, before the
  /// other channels are read; throws (ApiError) to refuse it.
  using Admit = std::function<void(std::size_t rows, std::size_t channels)>;
  /// Stored samples [from, to] (run time) of a finished run, `names` validated ("t" first).
  TraceTable stored_trace(std::int64_t id, const std::vector<std::string>& names, std::optional<double> from,
                          std::optional<double> to, const Admit& admit = {}) const;
  /// Samples [begin, end) of a live run's published rows.
  static TraceTable live_rows(const runs::LiveRun& run, const std::vector<std::string>& names, std::size_t begin,
                              std::size_t end);
  /// Channel names a run records (stored, live, or from its controller's registry entry).
  std::vector<std::string> channel_names(const db::RunRow& row) const;

  /// One of the `max_large_responses` slots for building a large answer (released on destruction).
  class LargeSlot {
   public:
    LargeSlot() = default;
    LargeSlot(const LargeSlot&) = delete;
    LargeSlot& operator=(const LargeSlot&) = delete;
    ~LargeSlot() {
      if (count_) count_->fetch_sub(1);
    }
    /// Takes a slot (no-op when held); throws ApiError 503 when all are taken.
    void take(std::atomic<int>& count, int max);
    bool held() const noexcept { return count_ != nullptr; }

   private:
    std::atomic<int>* count_ = nullptr;
  };

  /// The large-answer rules for an answer that reads `read_values` and returns `out_values`
  /// (samples x channels): 413 (ApiError) beyond max_response_values out; beyond
  /// large_response_values read, takes `slot` (503 when all are taken).
  void admit_answer(double read_values, double out_values, LargeSlot& slot) const;

 private:
  bool authorized(const http::Request& req, bool allow_query_token) const;
  bool origin_allowed(const http::Request& req) const;
  /// The refusal of a request whose Host header is missing (400) or not one of ours (421).
  std::optional<http::Response> check_host(const http::Request& req) const;
  bool cross_origin_allowed(const http::Request& req) const;

  // Handlers (api.md, in its order).
  http::Response health() const;
  http::Response version() const;
  http::Response controllers() const;
  http::Response plant() const;
  http::Response presets() const;
  http::Response openapi() const;
  http::Response stages() const;
  http::Response estop() const;
  http::Response estop_reset(const http::Request& req) const;
  http::Response create_run(const http::Request& req) const;
  http::Response list_runs(const http::Request& req) const;
  http::Response get_run(std::int64_t id) const;
  http::Response delete_run(std::int64_t id) const;
  http::Response stop_run(std::int64_t id) const;
  void patch_params(std::int64_t id, const http::Request& req, http::Respond respond) const;
  http::Response trace(std::int64_t id, const http::Request& req) const;
  http::Response events(std::int64_t id, const http::Request& req) const;
  http::Response limits() const;
  http::Response compare(const http::Request& req) const;
  http::Response create_suite(const http::Request& req) const;
  http::Response get_suite(std::int64_t id) const;
  // workflow_routes.cpp
  http::Response validate(const http::Request& req) const;
  http::Response list_gain_presets() const;
  http::Response save_gain_preset(const http::Request& req) const;
  http::Response delete_gain_preset(const std::string& name) const;
  http::Response list_suites() const;
  http::Response delete_suite(std::int64_t id) const;
  /// Saved presets first, then the built-in ones ("paper", "tuned") of the controller.
  PresetLookup preset_lookup() const;

  nlohmann::json detail(const db::RunRow& row, bool with_events) const;
  /// A finished run's trace or a running run's published samples, windowed.
  TraceTable window(const db::RunRow& row, const std::vector<std::string>& names, std::optional<double> from,
                    std::optional<double> to, const Admit& admit = {}) const;

  db::RunStore& store_;
  runs::RunManager& runs_;
  ApiOptions options_;
  StaticFiles static_files_;
  http::Router router_;
  std::string openapi_text_;
  std::vector<std::string> hosts_;
  std::shared_ptr<studies::StudyManager> studies_;  ///< /api/studies (api/studies_routes.cpp)
  std::shared_ptr<studies::TuneManager> tune_;      ///< /api/tune (api/tune_routes.cpp)
  mutable std::atomic<int> large_responses_{0};  ///< large trace/compare answers being built  ///< accepted Host names (lower case, no port, IPv6 in [])
};

/// The host name of a Host header or an origin's authority ("Example:80" -> "example",
/// "[::1]:8080" -> "[::1]"), lower case, without a trailing dot; empty when malformed.
std::string host_name(std::string_view authority);

/// Writer side of the suites: when `run_id` was the last run of its suite to finish and every
/// run has a result, evaluates the suite and caches it (RunManager::set_on_stored).
void cache_suite_if_complete(db::RunStore& store, std::int64_t run_id);

/// The API's error answer for an exception thrown by a handler: ApiError (its status), a config
/// error (400 naming the field), an unavailable store (503), a full disk (507), a full queue
/// (503 + Retry-After), a corrupt trace or anything else (500).
http::Response error_response(std::exception_ptr error);

/// Wraps a synchronous handler `Response f(req, params)`: exceptions become error_response().
template <class F>
http::Handler sync(F f) {
  return [f](const http::Request& req, const http::PathParams& params, http::Respond respond) {
    http::Response res;
    try {
      res = f(req, params);
    } catch (...) {
      res = error_response(std::current_exception());
    }
    respond(std::move(res));
  };
}

/// Throws ApiError 400 naming `field` unless `v` is a gain preset name a user may save: 1-80
/// characters of letters, digits, space and _ . + - (no leading/trailing space), not a built-in.
void check_preset_name(const nlohmann::json& v, const std::string& field);

/// Parses a run id path segment (digits only); throws ApiError 404 otherwise.
std::int64_t parse_id(const std::string& segment, const char* what = "run");

}  // namespace pealab::api

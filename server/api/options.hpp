#pragma once
// What `pealab serve` configures of the API: the gate (token, origins, hosts, the web root) and
// the bounds on what one request may cost (GET /api/limits serves them).
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "json/experiment_json.hpp"

namespace pealab::api {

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
};

}  // namespace pealab::api

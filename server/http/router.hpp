#pragma once
// Maps (method, path) to a handler. Patterns are literal segments and `{name}` placeholders
// ("/api/runs/{id}/trace"); a placeholder matches one non-empty segment. The table is
// enumerable, so a test can check that the OpenAPI document lists exactly these routes.
#include <map>
#include <string>
#include <vector>

#include "http/message.hpp"

namespace pealab::http {

using PathParams = std::map<std::string, std::string>;
using Handler = std::function<void(const Request&, const PathParams&, Respond)>;

/// Where a request's handler runs (HttpSession): inline on the network thread (cheap, no
/// database: health, schemas, static files), on the small-work pool (database reads and
/// writes of one run), or on the large-answer pool (traces, comparisons).
enum class Lane { kInline, kLight, kHeavy };

struct Route {
  std::string method;
  std::string pattern;
  Handler handler;
  Lane lane = Lane::kLight;
};

class Router {
 public:
  void add(std::string method, std::string pattern, Handler handler, Lane lane = Lane::kLight);

  enum class Match { kFound, kNoPath, kNoMethod };
  /// Finds the route of a request; fills `params` when found. kNoMethod lists allowed methods.
  Match match(const std::string& method, const std::string& path, const Route*& route, PathParams& params,
              std::string* allowed = nullptr) const;

  /// Dispatches to the matching handler, or answers 404 / 405 itself.
  void dispatch(const Request& req, Respond respond) const;

  const std::vector<Route>& routes() const noexcept { return routes_; }

 private:
  std::vector<Route> routes_;
};

}  // namespace pealab::http

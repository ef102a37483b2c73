#include "http/router.hpp"

namespace pealab::http {

namespace {
std::vector<std::string_view> segments(std::string_view path) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < path.size()) {
    if (path[i] == '/') {
      ++i;
      continue;
    }
    const auto j = path.find('/', i);
    out.push_back(path.substr(i, j == std::string_view::npos ? std::string_view::npos : j - i));
    if (j == std::string_view::npos) break;
    i = j;
  }
  return out;
}

bool match_pattern(std::string_view pattern, std::string_view path, PathParams& params) {
  // Trailing slashes are not the same resource; keep matching strict.
  if (path.size() > 1 && path.back() == '/') return false;
  const auto ps = segments(pattern), xs = segments(path);
  if (ps.size() != xs.size()) return false;
  PathParams found;
  for (std::size_t i = 0; i < ps.size(); ++i) {
    if (ps[i].size() > 2 && ps[i].front() == '{' && ps[i].back() == '}') {
      found[std::string(ps[i].substr(1, ps[i].size() - 2))] = std::string(xs[i]);
    } else if (ps[i] != xs[i]) {
      return false;
    }
  }
  params = std::move(found);
  return true;
}
}  // namespace

void Router::add(std::string method, std::string pattern, Handler handler, Lane lane) {
  routes_.push_back({std::move(method), std::move(pattern), std::move(handler), lane});
}

Router::Match Router::match(const std::string& method, const std::string& path, const Route*& route,
                            PathParams& params, std::string* allowed) const {
  bool path_found = false;
  for (const auto& r : routes_) {
    PathParams p;
    if (!match_pattern(r.pattern, path, p)) continue;
    path_found = true;
    if (allowed) *allowed += (allowed->empty() ? "" : ", ") + r.method;
    if (r.method == method || (method == "HEAD" && r.method == "GET")) {
      route = &r;
      params = std::move(p);
      return Match::kFound;
    }
  }
  return path_found ? Match::kNoMethod : Match::kNoPath;
}

void Router::dispatch(const Request& req, Respond respond) const {
  const Route* route = nullptr;
  PathParams params;
  std::string allowed;
  switch (match(req.method, req.path, route, params, &allowed)) {
    case Match::kFound: return route->handler(req, params, std::move(respond));
    case Match::kNoMethod: {
      auto r = Response::error(405, req.method + " is not allowed on " + req.path + " (allowed: " + allowed + ")");
      r.headers.emplace_back("Allow", allowed);
      return respond(std::move(r));
    }
    case Match::kNoPath: return respond(Response::error(404, "no such endpoint: " + req.path));
  }
}

}  // namespace pealab::http

#include "api/docs_routes.hpp"

namespace pealab::api {

bool is_docs_path(const std::string& path) noexcept {
  return path == "/docs" || path.rfind("/docs/", 0) == 0;
}

http::Response docs_response(const StaticFiles& files, const std::string& path) {
  if (path == "/docs") {
    http::Response r;
    r.status = 301;
    r.content_type.clear();
    r.headers.emplace_back("Location", "/docs/");
    return r;
  }
  const std::string rest = path.substr(std::string("/docs/").size());
  const bool page = rest.empty() || rest.back() == '/' || rest.ends_with(".html");
  // Rendered pages live in vendor/docs/ (built, gitignored); sources and images in docs/.
  http::Response r = page ? files.serve("/vendor/docs/" + rest + (rest.empty() || rest.back() == '/' ? "index.html" : ""))
                          : files.serve(path);
  if (r.status == 404) {
    r = http::Response::error(404, "not found: " + path);
    if (page && files.serve("/vendor/docs/index.html").status == 404)
      r = http::Response::error(404, "not found: " + path + " (the docs are not rendered here: build the web_vendor target)");
  }
  return r;
}

}  // namespace pealab::api

#include "api/static_files.hpp"

#include <algorithm>
#include <filesystem>
#include <iterator>
#include <fstream>
#include <sstream>

namespace pealab::api {

namespace fs = std::filesystem;

std::string StaticFiles::content_type(const std::string& path) {
  const auto dot = path.rfind('.');
  std::string ext = dot == std::string::npos ? "" : path.substr(dot + 1);
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (ext == "html" || ext == "htm") return "text/html; charset=utf-8";
  if (ext == "js" || ext == "mjs") return "text/javascript; charset=utf-8";
  if (ext == "css") return "text/css; charset=utf-8";
  if (ext == "json" || ext == "map") return "application/json";
  if (ext == "svg") return "image/svg+xml";
  if (ext == "png") return "image/png";
  if (ext == "jpg" || ext == "jpeg") return "image/jpeg";
  if (ext == "gif") return "image/gif";
  if (ext == "ico") return "image/x-icon";
  if (ext == "webp") return "image/webp";
  if (ext == "woff2") return "font/woff2";
  if (ext == "woff") return "font/woff";
  if (ext == "txt" || ext == "md") return "text/plain; charset=utf-8";
  if (ext == "wasm") return "application/wasm";
  return "application/octet-stream";
}

http::Response StaticFiles::serve(const std::string& path) const {
  const auto not_found = [&] { return http::Response::error(404, "not found: " + path); };
  if (path.empty() || path[0] != '/') return not_found();
  std::string rel = path == "/" ? "index.html" : path.substr(1);
  if (!rel.empty() && rel.back() == '/') rel += "index.html";
  // Reject traversal and hidden names before touching the file system.
  if (rel.find('\\') != std::string::npos || rel.find('\0') != std::string::npos) return not_found();
  for (std::size_t i = 0; i <= rel.size();) {
    const auto j = std::min(rel.find('/', i), rel.size());
    const std::string seg = rel.substr(i, j - i);
    if (seg.empty() || seg[0] == '.') return not_found();  // "", ".", "..", ".git", ...
    i = j + 1;
  }
  // The web root is also the source folder (web/CMakeLists.txt, package.json, node_modules/):
  // serve only what the dashboard is made of.
  const std::string first = rel.substr(0, rel.find('/'));
  const bool is_dir = rel.find('/') != std::string::npos;
  static const char* const kFiles[] = {"index.html", "favicon.svg"};
  static const char* const kDirs[] = {"css", "js", "vendor", "docs"};
  const auto listed = [&first](const auto& names) {
    return std::find(std::begin(names), std::end(names), first) != std::end(names);
  };
  if (is_dir ? !listed(kDirs) : !listed(kFiles)) return not_found();
  std::error_code ec;
  const fs::path root = fs::canonical(root_, ec);
  if (ec) return http::Response::error(404, "the web UI is not there (no directory '" + root_ + "')");
  const fs::path file = fs::weakly_canonical(root / rel, ec);
  if (ec) return not_found();
  // The resolved file must still be under the root (a symlink may point elsewhere).
  const auto r = root.native(), f = file.native();
  if (f.size() <= r.size() || f.compare(0, r.size(), r) != 0 || f[r.size()] != '/') return not_found();
  if (!fs::is_regular_file(file, ec)) return not_found();
  std::ifstream in(file, std::ios::binary);
  if (!in) return not_found();
  std::ostringstream os;
  os << in.rdbuf();
  http::Response res;
  res.status = 200;
  res.content_type = content_type(file.string());
  res.body = os.str();
  res.headers.emplace_back("Cache-Control", "no-cache");
  res.headers.emplace_back("X-Content-Type-Options", "nosniff");
  return res;
}

}  // namespace pealab::api

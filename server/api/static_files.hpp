#pragma once
// Static files of the web UI, served from one root directory only: "/" is index.html; only the
// dashboard's assets (index.html, favicon.svg, css/, js/, vendor/, docs/) are served, so the
// build files next to them (CMakeLists.txt, package.json, node_modules/) are not; any other
// path, and any that is not a plain file under the root (.., hidden names, symlinks that lead
// out) is a 404.
#include <optional>
#include <string>

#include "http/message.hpp"

namespace pealab::api {

class StaticFiles {
 public:
  explicit StaticFiles(std::string root) : root_(std::move(root)) {}
  /// The response for a decoded URL path (200 with the file, or 404).
  http::Response serve(const std::string& path) const;
  /// Content type by file extension (".js" -> "text/javascript; charset=utf-8").
  static std::string content_type(const std::string& path);
  const std::string& root() const noexcept { return root_; }

 private:
  std::string root_;
};

}  // namespace pealab::api

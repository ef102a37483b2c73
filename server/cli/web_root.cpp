#include "cli/web_root.hpp"

#include <filesystem>
#include <system_error>
#include <vector>

#ifndef PEALAB_SOURCE_WEB_DIR
#define PEALAB_SOURCE_WEB_DIR ""
#endif

namespace pealab::cli {

namespace fs = std::filesystem;

bool has_dashboard(const std::string& dir) {
  std::error_code ec;
  return !dir.empty() && fs::is_regular_file(fs::path(dir) / "index.html", ec);
}

std::string find_web_root(std::string* tried) {
  std::vector<fs::path> candidates;
  std::error_code ec;
  const fs::path exe = fs::read_symlink("/proc/self/exe", ec);  // Linux: the running binary
  if (!ec) {
    const fs::path dir = exe.parent_path();
    candidates.push_back(dir.parent_path() / "share" / "pealab" / "web");
    candidates.push_back(dir / "web");
    candidates.push_back(dir.parent_path() / "web");
  }
  if (*PEALAB_SOURCE_WEB_DIR) candidates.emplace_back(PEALAB_SOURCE_WEB_DIR);
  for (const auto& c : candidates) {
    if (tried) *tried += (tried->empty() ? "" : ", ") + c.lexically_normal().string();
    if (has_dashboard(c.string())) return c.lexically_normal().string();
  }
  return "";
}

}  // namespace pealab::cli

#pragma once
// Where `pealab serve` finds the dashboard when --web-root is not given: next to the binary
// (<exe>/../share/pealab/web, <exe>/web, <exe>/../web), else the source tree's web/ baked in at
// build time. Starting the server from another directory must not serve 404s.
#include <string>

namespace pealab::cli {

/// The first candidate holding index.html, or "" when none does. `tried` lists the candidates.
std::string find_web_root(std::string* tried = nullptr);

/// True when `dir` holds the dashboard's index.html.
bool has_dashboard(const std::string& dir);

}  // namespace pealab::cli

#pragma once
// The user docs under /docs/: the pages the build rendered from web/docs/*.md (web/tools/
// render_docs.mjs, into <web root>/vendor/docs/) and, beside them, the Markdown sources and
// images of web/docs/ as they are. "/docs" redirects to "/docs/", the docs home.
#include <string>

#include "api/static_files.hpp"
#include "http/message.hpp"

namespace pealab::api {

/// True for "/docs" and every path under "/docs/".
bool is_docs_path(const std::string& path) noexcept;

/// The answer for a docs path: "x/" and "x.html" from the rendered tree, anything else (x.md,
/// images) from web/docs/; 404 naming the path asked for when there is no such page or file.
http::Response docs_response(const StaticFiles& files, const std::string& path);

}  // namespace pealab::api

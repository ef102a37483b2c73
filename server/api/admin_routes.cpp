// POST /api/admin/reload: the admin's stages file and plugins directory read again without a
// restart (what SIGHUP does). It takes no body: the files are the ones `pealab serve` was
// started with, never a client's.
#include "api/errors.hpp"
#include "api/routes.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

void add_admin_routes(Routes& r, const Deps& d) {
  r.group("admin", "the admin's configuration: stages and plugins reloaded without a restart");
  r.schema("Reload", schema(R"json({
      "type": "object",
      "required": ["stages", "plugins"],
      "properties": {
        "stages": {
          "type": "object",
          "required": ["file", "added", "removed", "changed", "unchanged"],
          "properties": {
            "file": {"type": "string", "nullable": true, "description": "the --stages file read again (null: none configured)"},
            "added": {"type": "array", "items": {"type": "string"}},
            "removed": {"type": "array", "items": {"type": "string"}},
            "changed": {"type": "array", "items": {"type": "string"},
                        "description": "stages whose settings, calibration or safety changed (their link reopens)"},
            "unchanged": {"type": "array", "items": {"type": "string"}}
          }
        },
        "plugins": {
          "type": "object",
          "required": ["dir", "loaded", "unchanged", "failed", "missing"],
          "properties": {
            "dir": {"type": "string", "nullable": true, "description": "the --plugins directory read again (null: none configured)"},
            "loaded": {
              "type": "array",
              "items": {
                "type": "object",
                "required": ["file", "sha256", "types"],
                "properties": {
                  "file": {"type": "string"},
                  "sha256": {"type": "string"},
                  "name": {"type": "string"},
                  "types": {"type": "array", "items": {"type": "string"}, "description": "controller types it registered"}
                }
              }
            },
            "unchanged": {"type": "array", "items": {"type": "string"}, "description": "loaded before, same SHA-256: not opened again"},
            "failed": {
              "type": "array",
              "items": {
                "type": "object",
                "required": ["file", "error"],
                "properties": {"file": {"type": "string"}, "error": {"type": "string"}}
              },
              "description": "refused files (the others still load), and loaded files changed since (a restart loads them)"
            },
            "missing": {"type": "array", "items": {"type": "string"},
                        "description": "loaded before, gone from the directory: their controllers stay until a restart"}
          }
        }
      }
    })json"));
  r.add(Operation("POST", "/api/admin/reload", "reloadConfiguration",
                  "read the stages file and the plugins directory the server was started with again (as SIGHUP does): "
                  "stages added, removed or changed, new plugins loaded")
            .about("Takes no body. Refused (409) while any run is queued or running, while a stage is held, or while "
                   "another reload runs. A stages file that no longer parses or validates changes nothing (422: error "
                   "and field name the file's field). A plugin refused is listed in plugins.failed and the others "
                   "still load; a loaded plugin is never opened twice nor unloaded (a changed file is reported, and "
                   "loaded at the next start).")
            .takes(schema(R"json({"type": "object", "additionalProperties": false,
                                  "description": "nothing: no body, or {}"})json"), false)
            .returns(200, "what changed", ref("Reload"))
            .fails(400, "a body other than {}: the route takes none")
            .fails(409, "a run is queued or running, a stage is held, or another reload is in progress (error says which)")
            .fails(422, "the stages file does not parse or validate (error names the file, field the field); the stages "
                        "configured before stay in place")
            .on(http::Lane::kLight),  // file reads and dlopen: on a pool thread, never an I/O thread
        sync([&d](const Request& q, const http::PathParams&) {
          if (!q.body.empty() && q.body.find_first_not_of(" \t\r\n") != std::string::npos &&
              q.body.find_first_not_of(" \t\r\n{}") != std::string::npos)
            throw ApiError(400, "POST /api/admin/reload takes no body: it reads the stages file and plugins directory "
                                "pealab serve was started with (--stages, --plugins), never a file or stage a client names");
          const ReloadOutcome out = d.reload();
          return Response::json(out.status, out.body);
        }));
}

}  // namespace pealab::api

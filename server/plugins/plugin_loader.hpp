#pragma once
// Loads controller plugins (shared libraries exporting pealab_plugin_entry, see
// core/control/plugin_api.hpp) into the controller registry. Only from paths the admin gives on
// the command line (`pealab serve --plugins DIR`, `pealab run --plugin PATH`); never from a
// client. Plugins are trusted code running in the server process.
#include <stdexcept>
#include <string>
#include <vector>

namespace pealab::plugins {

/// A refused plugin; what() names the file and the reason.
class PluginError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One loaded plugin file.
struct LoadedPlugin {
  std::string file;    ///< absolute path
  std::string sha256;  ///< hex SHA-256 of the file
  std::string name;    ///< the plugin's own name
  std::vector<std::string> types;  ///< controller types it registered
};

/// dlopen(RTLD_NOW | RTLD_LOCAL), check the ABI version and every descriptor, then register all
/// of them (all or none). Throws PluginError naming the file: not loadable, no entry point,
/// wrong ABI, a descriptor that does not validate, a duplicate type name. Never unloaded.
LoadedPlugin load_plugin(const std::string& path);
/// Every regular file ending in ".so" directly in `dir`, in name order. Throws PluginError when
/// `dir` is not a readable directory or any plugin is refused.
std::vector<LoadedPlugin> load_plugin_dir(const std::string& dir);

/// What a reload of the plugins directory did.
struct DirReload {
  std::vector<LoadedPlugin> loaded;   ///< new files, loaded and registered now
  std::vector<std::string> unchanged;  ///< loaded before with the same SHA-256: not opened again
  struct Failure {
    std::string file, error;
  };
  std::vector<Failure> failed;  ///< refused (as load_plugin), or changed since they were loaded
  /// Loaded before and no longer in the directory: their controllers stay registered (their
  /// code may still run) until the server restarts.
  std::vector<std::string> missing;
};
/// A reload (POST /api/admin/reload, SIGHUP): every ".so" in `dir` not loaded yet is loaded as
/// load_plugin() does; one refused is reported and the others still load. A file loaded before
/// is never opened again: same SHA-256, unchanged; another one, failed ("changed since it was
/// loaded"): the loaded code stays in use (a live controller may run it; nothing is ever
/// unloaded) until a restart. Throws PluginError only when `dir` is not a readable directory.
DirReload reload_plugin_dir(const std::string& dir);

}  // namespace pealab::plugins

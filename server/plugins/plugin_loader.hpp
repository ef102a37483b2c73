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

}  // namespace pealab::plugins

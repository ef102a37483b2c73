#include "plugins/plugin_loader.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <filesystem>
#include <map>
#include <mutex>
#include <set>

#include "control/plugin_adapter.hpp"
#include "plugins/sha256.hpp"

namespace pealab::plugins {

namespace fs = std::filesystem;

namespace {
// Every plugin file loaded by this process (absolute path -> its load), and the lock that
// serialises loads (the registry check and the registration are one step).
struct Loaded {
  std::mutex mutex;
  std::map<std::string, LoadedPlugin> files;
};
Loaded& loaded() {
  static Loaded l;
  return l;
}

LoadedPlugin load_locked(const std::string& path);
}  // namespace

LoadedPlugin load_plugin(const std::string& path) {
  std::lock_guard lock(loaded().mutex);
  return load_locked(path);
}

namespace {
LoadedPlugin load_locked(const std::string& path) {
  std::error_code ec;
  const fs::path abs = fs::absolute(path, ec);
  const std::string file = ec ? path : abs.lexically_normal().string();
  const auto refuse = [&](const std::string& why) { return PluginError("plugin " + file + ": " + why); };
  if (!fs::is_regular_file(file, ec)) throw refuse("not a regular file");
  LoadedPlugin out;
  out.file = file;
  try {
    out.sha256 = sha256_file(file);
  } catch (const std::exception& e) {
    throw refuse(e.what());
  }
  void* handle = dlopen(file.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (!handle) {
    const char* err = dlerror();
    throw refuse(std::string("cannot be loaded: ") + (err ? err : "dlopen failed"));
  }
  // Refused plugins are closed again; accepted ones stay loaded for the life of the process
  // (their descriptors and code are referenced by the registry and by runs).
  const auto close_and = [&](const std::string& why) {
    dlclose(handle);
    return refuse(why);
  };
  dlerror();
  void* sym = dlsym(handle, "pealab_plugin_entry");
  if (!sym) throw close_and("no entry point: it must export extern \"C\" const pealab_plugin* pealab_plugin_entry(void)");
  const pealab_plugin* p = nullptr;
  try {
    p = reinterpret_cast<pealab_plugin_entry_fn>(sym)();
  } catch (...) {
    throw close_and("pealab_plugin_entry threw");
  }
  if (!p) throw close_and("pealab_plugin_entry returned null");
  if (p->abi_version != PEALAB_PLUGIN_ABI_VERSION)
    throw close_and("built for plugin ABI " + std::to_string(p->abi_version) + ", this pealab has ABI " +
                    std::to_string(PEALAB_PLUGIN_ABI_VERSION) + " (rebuild it against this SDK)");
  if (p->descriptor_size != sizeof(PluginDescriptor))
    throw close_and("descriptor size " + std::to_string(p->descriptor_size) + " does not match this pealab's " +
                    std::to_string(sizeof(PluginDescriptor)) + " (rebuild it against this SDK)");
  if (p->count == 0 || !p->controllers) throw close_and("declares no controllers");
  out.name = p->name ? p->name : "";
  std::set<std::string> seen;
  for (std::size_t i = 0; i < p->count; ++i) {
    const PluginDescriptor& d = p->controllers[i];
    if (auto problem = check_descriptor(d)) throw close_and("controller " + std::to_string(i) + ": " + *problem);
    if (!d.create) throw close_and("controller '" + std::string(d.type) + "' has no create function");
    const std::string type(d.type);
    if (!seen.insert(type).second) throw close_and("declares controller type '" + type + "' twice");
    if (const auto* old = find_controller(type))
      throw close_and("duplicate controller type '" + type + "'" +
                      (old->plugin_file.empty() ? " (a built-in)" : " (already loaded from " + old->plugin_file + ")"));
  }
  for (std::size_t i = 0; i < p->count; ++i) {
    const auto& reg = register_controller(PluginAdapter::wrap(p->controllers[i], out.file, out.sha256));
    out.types.emplace_back(reg.type);
  }
  loaded().files[out.file] = out;
  return out;
}

std::vector<fs::path> so_files(const std::string& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw PluginError("plugins directory '" + dir + "' is not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir, ec))
    if (e.is_regular_file() && e.path().extension() == ".so") files.push_back(e.path());
  if (ec) throw PluginError("plugins directory '" + dir + "': " + ec.message());
  std::sort(files.begin(), files.end());
  return files;
}
}  // namespace

std::vector<LoadedPlugin> load_plugin_dir(const std::string& dir) {
  std::vector<LoadedPlugin> out;
  for (const auto& f : so_files(dir)) out.push_back(load_plugin(f.string()));
  return out;
}

DirReload reload_plugin_dir(const std::string& dir) {
  const auto files = so_files(dir);
  std::lock_guard lock(loaded().mutex);
  DirReload out;
  std::vector<std::string> seen;
  for (const auto& f : files) {
    std::error_code ec;
    const fs::path abs = fs::absolute(f, ec);
    const std::string file = ec ? f.string() : abs.lexically_normal().string();
    seen.push_back(file);
    const auto old = loaded().files.find(file);
    if (old == loaded().files.end()) {
      try {
        out.loaded.push_back(load_locked(file));
      } catch (const std::exception& e) {  // PluginError, or anything a plugin's set-up threw
        out.failed.push_back({file, e.what()});
      }
      continue;
    }
    // Never opened twice: dlopen would hand back the loaded copy anyway (same path), and the
    // old code may be running in a live controller, so it is never closed.
    std::string sha;
    try {
      sha = sha256_file(file);
    } catch (const std::exception& e) {
      out.failed.push_back({file, "plugin " + file + ": " + e.what()});
      continue;
    }
    if (sha == old->second.sha256)
      out.unchanged.push_back(file);
    else
      out.failed.push_back({file, "plugin " + file + ": changed since it was loaded (SHA-256 " + old->second.sha256.substr(0, 12) +
                                      "..., now " + sha.substr(0, 12) +
                                      "...): the loaded version stays in use until pealab serve restarts (a loaded "
                                      "plugin is never unloaded); to add a new version now, give it a new file name "
                                      "and new controller type names"});
  }
  std::error_code ec;
  fs::path here = fs::absolute(dir, ec).lexically_normal();
  if (!here.has_filename()) here = here.parent_path();  // "plugins/" names the same directory
  for (const auto& [file, p] : loaded().files)
    if (std::find(seen.begin(), seen.end(), file) == seen.end() && fs::path(file).parent_path() == here)
      out.missing.push_back(file);
  return out;
}

}  // namespace pealab::plugins

#pragma once
// AdminReload: `pealab serve`'s reload of the admin's configuration without a restart (POST
// /api/admin/reload and SIGHUP do the same): the stages file and the plugins directory the
// server was started with, re-read from the same paths (a client never names a file or gives a
// stage). All or nothing for the stages: a file that does not parse or validate leaves the
// stages as they were (422 naming the file and field). Refused (409) while any run is queued
// or running, or a stage is held; one reload at a time (a second one meanwhile gets 409).
#include <functional>
#include <mutex>
#include <string>

#include "api/routes.hpp"
#include "runs/run_manager.hpp"

namespace pealab::cli {

class AdminReload {
 public:
  /// Empty `stages_file` / `plugins_dir`: that part was not configured and is not reloaded.
  AdminReload(runs::RunManager& runs, std::string stages_file, std::string plugins_dir)
      : runs_(runs), stages_file_(std::move(stages_file)), plugins_dir_(std::move(plugins_dir)) {}

  /// Thread-safe. 200 {stages: {file, added, removed, changed, unchanged}, plugins: {dir, loaded:
  /// [{file, sha256, types}], unchanged, failed: [{file, error}], missing}}; 409 or 422 {error,
  /// field?, file?}. `source` ("POST /api/admin/reload", "SIGHUP") goes into the server log.
  api::ReloadOutcome reload(const std::string& source);
  /// Called (inside the reload) when plugins were loaded, e.g. to make the API document again.
  void on_plugins_loaded(std::function<void()> f) { on_plugins_loaded_ = std::move(f); }

 private:
  api::ReloadOutcome reload_locked();

  runs::RunManager& runs_;
  const std::string stages_file_;
  const std::string plugins_dir_;
  std::function<void()> on_plugins_loaded_;
  std::mutex mutex_;
};

}  // namespace pealab::cli

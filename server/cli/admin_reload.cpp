#include "cli/admin_reload.hpp"

#include <spdlog/spdlog.h>

#include "json/experiment_json.hpp"
#include "plugins/plugin_loader.hpp"
#include "stages/stage_registry.hpp"

namespace pealab::cli {

using Json = nlohmann::json;

api::ReloadOutcome AdminReload::reload(const std::string& source) {
  std::unique_lock lock(mutex_, std::try_to_lock);
  api::ReloadOutcome out;
  if (!lock.owns_lock())
    out = {409, {{"error", "another reload is in progress; try again when it has answered"}}};
  else
    out = reload_locked();
  if (auto log = spdlog::get("pealab")) {
    if (out.status == 200)
      log->info("reload source=\"{}\" stages={} plugins={}", source, out.body["stages"].dump(), out.body["plugins"].dump());
    else
      log->warn("reload source=\"{}\" status={} refused: {}", source, out.status, out.body.value("error", ""));
  }
  return out;
}

api::ReloadOutcome AdminReload::reload_locked() {
  // Any run at all: simpler to explain than which run uses what (a simulated run may use a
  // plugin controller, a stage run its stage), and a lab reloads between runs.
  const auto c = runs_.counts();
  if (const auto active = runs_.active_runs(); !active.empty() || c.queued + c.running > 0) {
    std::string which;
    for (std::size_t i = 0; i < active.size() && i < 5; ++i) {
      const auto& [id, stage] = active[i];
      which += (which.empty() ? "" : ", ") + std::string("run ") + std::to_string(id) +
               (stage.empty() ? " (simulated)" : " on stage '" + stage + "'");
    }
    if (active.size() > 5) which += " and " + std::to_string(active.size() - 5) + " more";
    if (which.empty()) which = std::to_string(c.queued + c.running) + " run(s)";
    return {409,
            {{"error", "reload refused: " + which + (active.size() == 1 ? " is" : " are") + " queued or running; stages and plugins are reloaded only while no "
                           "run is queued or running (stop them or let them end, then reload)"},
             {"running", c.running},
             {"queued", c.queued}}};
  }

  Json stages = {{"file", stages_file_.empty() ? Json(nullptr) : Json(stages_file_)},
                 {"added", Json::array()},
                 {"removed", Json::array()},
                 {"changed", Json::array()},
                 {"unchanged", Json::array()}};
  if (!stages_file_.empty()) {
    std::vector<stages::StageConfig> next;
    try {
      next = stages::load_stages_file(stages_file_);
    } catch (const json::ConfigError& e) {
      Json err = {{"error", "stages file " + stages_file_ + ": " + e.what() +
                                " (nothing was reloaded: the stages configured before stay in place)"},
                  {"file", stages_file_}};
      if (!e.field().empty()) err["field"] = e.field();
      return {422, std::move(err)};
    }
    try {
      const stages::StageDiff d = runs_.reload_stages(std::move(next));
      stages["added"] = d.added;
      stages["removed"] = d.removed;
      stages["changed"] = d.changed;
      stages["unchanged"] = d.unchanged;
    } catch (const runs::ReloadRefused& e) {
      return {409, {{"error", std::string("reload refused: ") + e.what()}}};
    }
  }

  Json plugins = {{"dir", plugins_dir_.empty() ? Json(nullptr) : Json(plugins_dir_)},
                  {"loaded", Json::array()},
                  {"unchanged", Json::array()},
                  {"failed", Json::array()},
                  {"missing", Json::array()}};
  if (!plugins_dir_.empty()) {
    try {
      const plugins::DirReload r = plugins::reload_plugin_dir(plugins_dir_);
      for (const auto& p : r.loaded)
        plugins["loaded"].push_back({{"file", p.file}, {"sha256", p.sha256}, {"name", p.name}, {"types", p.types}});
      plugins["unchanged"] = r.unchanged;
      for (const auto& f : r.failed) plugins["failed"].push_back({{"file", f.file}, {"error", f.error}});
      plugins["missing"] = r.missing;
      if (!r.loaded.empty() && on_plugins_loaded_) on_plugins_loaded_();
    } catch (const plugins::PluginError& e) {
      plugins["failed"].push_back({{"file", plugins_dir_}, {"error", e.what()}});
    }
  }
  return {200, {{"stages", std::move(stages)}, {"plugins", std::move(plugins)}}};
}

}  // namespace pealab::cli

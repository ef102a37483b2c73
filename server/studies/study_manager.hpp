#pragma once
// Studies posted to the server: every point is a task on the RunManager's worker pool (between
// stored runs), run metrics only and stored as a run of the study as soon as it ends. When the
// last point is in, the best and worst `keep_traces` points (by `rank_by`) are run again as
// ordinary stored runs with traces and take their points' places; any other point can be re-run
// with its trace on request. Cancel skips the points not yet started.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "db/run_store.hpp"
#include "db/study_store.hpp"
#include "json/study_json.hpp"
#include "runs/run_manager.hpp"
#include "runs/task_lifeline.hpp"

namespace pealab::studies {

class StudyManager {
 public:
  struct Options {
    std::size_t max_active = 4;  ///< studies running at once (503 beyond)
    /// controller.preset of a stored spec, when a point is rerun (the server's saved and
    /// built-in gain presets; unset: a spec naming a preset cannot be rerun).
    json::PresetLookup presets;
  };
  /// `db_path` is the file `store` opened; studies left running by a previous server are marked
  /// interrupted here.
  StudyManager(db::RunStore& store, runs::RunManager& runs, const std::string& db_path, Options options);
  ~StudyManager();  ///< running studies become `interrupted`

  /// Stores the study and queues its points; returns its id. Throws runs::QueueFull when
  /// `max_active` studies are running or the server is stopping.
  std::int64_t submit(std::shared_ptr<const json::Study> study);

  enum class StopOutcome { kNotFound, kAlreadyEnded, kStopping };
  StopOutcome stop(std::int64_t id);
  /// Deletes an ended study with all its runs, giving their space back (RunStore::remove_study);
  /// kActive while it is running or any of its runs is queued or running.
  db::RemoveResult remove(std::int64_t id);

  /// The study as `pealab study --json` lists it plus status, progress, elapsed_s, eta_s;
  /// null when there is no such study.
  nlohmann::json get(std::int64_t id);
  /// [{id, name, kind, status, points, created_at}], newest first.
  nlohmann::json list();
  /// Runs point `index` again with its trace (an ordinary stored run that takes the point's
  /// place); returns the new run id, nullopt if no such study/point. Throws runs::QueueFull.
  std::optional<std::int64_t> rerun(std::int64_t id, std::int64_t index);

  struct Active;

 private:
  void finish(const std::shared_ptr<Active>& a);
  std::int64_t rerun_point(std::int64_t id, const json::Study& study, std::int64_t index);

  // Tasks still queued on the RunManager may outlive this object (runs/task_lifeline.hpp).
  runs::TaskLifeline life_;

  db::RunStore& store_;
  runs::RunManager& runs_;
  std::shared_ptr<db::StudyStore> studies_;
  Options options_;
  std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<Active>> active_;
};

}  // namespace pealab::studies

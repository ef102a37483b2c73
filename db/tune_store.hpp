#pragma once
// TuneStore: the tune_jobs table (migration 0009), one row per tuning job posted to POST
// /api/tune. Like StudyStore it opens its own connection on the RunStore's file after the
// RunStore has applied the migrations; the preset a job saves goes through RunStore.
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace pealab::db {

class Connection;

/// A stored tuning job (a row of `tune_jobs`).
struct TuneJobRow {
  std::int64_t id = 0;
  std::string controller;
  std::int64_t budget = 0, seed = 0;
  std::string scenarios_json, stage, preset, status;
  std::int64_t evaluations = 0;
  std::optional<double> best_cost, paper_cost;
  std::optional<std::string> params_json;
  std::string history_json;
  bool preset_saved = false;
  std::optional<std::string> error;
  std::string created_at;
  std::optional<std::string> started_at, finished_at;
  std::string options_json = "{}";          ///< {"max_ms_db", "objective", "fixed"}
  std::optional<std::string> margins_json;  ///< the result's measured margins
};

/// What a job asks for, as stored when it is created (status `queued`).
struct NewTuneJob {
  std::string controller;
  std::int64_t budget = 0, seed = 0;
  std::string scenarios_json, stage, preset;
  std::string options_json = "{}";
};

/// Where a job stands (written while it runs and when it ends).
struct TuneJobProgress {
  std::int64_t evaluations = 0;
  std::optional<double> best_cost, paper_cost;
  std::optional<std::string> params_json;
  std::string history_json = "[]";
  std::optional<std::string> margins_json;  ///< written when the job ends
};

class TuneStore {
 public:
  /// `path` is the database a RunStore has already opened (and migrated).
  explicit TuneStore(const std::string& path);
  ~TuneStore();
  TuneStore(const TuneStore&) = delete;
  TuneStore& operator=(const TuneStore&) = delete;

  /// Stores a job as `queued`; returns its id.
  std::int64_t create_job(const NewTuneJob& job);
  /// queued -> running (started_at now).
  void start_job(std::int64_t id);
  /// Progress of a running job.
  void save_progress(std::int64_t id, const TuneJobProgress& p);
  /// Ends a queued or running job: completed | cancelled | failed | interrupted, with its last
  /// progress, whether the preset was saved and (failed) why.
  void finish_job(std::int64_t id, const std::string& status, const TuneJobProgress& p, bool preset_saved,
                  const std::optional<std::string>& error);
  /// Startup recovery: queued and running jobs become `interrupted`. Returns how many.
  int mark_interrupted();

  std::optional<TuneJobRow> get_job(std::int64_t id);
  /// Newest first.
  std::vector<TuneJobRow> list_jobs(std::int64_t limit = 50);

 private:
  std::mutex mutex_;
  std::unique_ptr<Connection> conn_;
};

}  // namespace pealab::db

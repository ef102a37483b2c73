#pragma once
// StudyStore: the studies table and the link of runs to the study whose points they are
// (migration 0008). It opens its own connection on the RunStore's file, after the RunStore has
// applied the migrations, and writes only the study columns: the runs themselves are stored
// through RunStore, so a study's run is an ordinary run everywhere else.
#include <cstdint>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

namespace pealab::db {

class Connection;

/// A stored study (a row of `studies`).
struct StudyRow {
  std::int64_t id = 0;
  std::string name, kind, spec_json, digest, status, source, created_at;
  std::optional<std::string> finished_at, error, results_digest;
  std::int64_t points = 0;
};

/// One run of a study, as the study lists it.
struct StudyRunRow {
  std::int64_t run_id = 0;
  std::int64_t index = 0;
  std::string point_json, status;
  std::optional<std::string> metrics_json, error;
  bool has_trace = false;  ///< channels are stored for this run
};

class StudyStore {
 public:
  /// `path` is the database a RunStore has already opened (and migrated).
  explicit StudyStore(const std::string& path);
  ~StudyStore();
  StudyStore(const StudyStore&) = delete;
  StudyStore& operator=(const StudyStore&) = delete;

  /// Stores a study as `running`; returns its id. (Merged studies are stored whole by
  /// RunStore::import_study.)
  std::int64_t create_study(const std::string& name, const std::string& kind, const std::string& spec_json,
                            const std::string& digest, std::int64_t points, const std::string& source);
  /// Marks run `run_id` as point `index` of the study.
  void attach_run(std::int64_t study_id, std::int64_t run_id, std::int64_t index, const std::string& point_json);
  /// Startup recovery: running studies become `interrupted`. Returns how many.
  int mark_interrupted();

  std::optional<StudyRow> get_study(std::int64_t id);
  std::vector<StudyRow> list_studies(std::int64_t limit = 50);
  /// The study's runs in point order.
  std::vector<StudyRunRow> study_runs(std::int64_t id);

 private:
  std::mutex mutex_;
  std::unique_ptr<Connection> conn_;
};

}  // namespace pealab::db

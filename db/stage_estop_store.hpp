#pragma once
// StageEstopStore: the stage_estops table (migration 0010), the latched emergency stops of real
// stages. Like TuneStore it opens its own connection on a database a RunStore has already opened
// and migrated. The latch is stored before POST /api/estop answers, so it survives a restart.
#include <memory>
#include <mutex>
#include <string>
#include <vector>

namespace pealab::db {

class Connection;

/// A latched stage (a row of `stage_estops`).
struct StageEstopRow {
  std::string stage, latched_at, reason, source;
};

class StageEstopStore {
 public:
  /// `path` is the database a RunStore has already opened (and migrated).
  explicit StageEstopStore(const std::string& path);
  ~StageEstopStore();
  StageEstopStore(const StageEstopStore&) = delete;
  StageEstopStore& operator=(const StageEstopStore&) = delete;

  /// Latches a stage (a stage already latched keeps its first time and reason).
  void latch(const StageEstopRow& row);
  /// Releases a stage (nothing when it was not latched).
  void release(const std::string& stage);
  /// Every latched stage, by name.
  std::vector<StageEstopRow> latched();

 private:
  std::mutex mutex_;
  std::unique_ptr<Connection> conn_;
};

}  // namespace pealab::db

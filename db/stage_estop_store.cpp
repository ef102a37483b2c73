#include "db/stage_estop_store.hpp"

#include "db/sqlite.hpp"

namespace pealab::db {

StageEstopStore::StageEstopStore(const std::string& path) : conn_(std::make_unique<Connection>(path, false)) {}
StageEstopStore::~StageEstopStore() = default;

void StageEstopStore::latch(const StageEstopRow& r) {
  std::lock_guard lock(mutex_);
  conn_->prepare("INSERT OR IGNORE INTO stage_estops (stage, latched_at, reason, source) VALUES (?1, ?2, ?3, ?4)")
      .bind(1, r.stage)
      .bind(2, r.latched_at)
      .bind(3, r.reason)
      .bind(4, r.source)
      .exec();
}

void StageEstopStore::release(const std::string& stage) {
  std::lock_guard lock(mutex_);
  conn_->prepare("DELETE FROM stage_estops WHERE stage = ?1").bind(1, stage).exec();
}

std::vector<StageEstopRow> StageEstopStore::latched() {
  std::lock_guard lock(mutex_);
  std::vector<StageEstopRow> out;
  auto s = conn_->prepare("SELECT stage, latched_at, reason, source FROM stage_estops ORDER BY stage");
  while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2), s.text(3)});
  return out;
}

}  // namespace pealab::db

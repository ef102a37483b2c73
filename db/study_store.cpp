#include "db/study_store.hpp"

#include "db/sqlite.hpp"

namespace pealab::db {

namespace {
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";
const std::string kStudyColumns =
    "id, name, kind, spec, digest, points, status, source, created_at, finished_at, error, results_digest";

StudyRow read_study(const Statement& s) {
  StudyRow r;
  r.id = s.int64(0);
  r.name = s.text(1);
  r.kind = s.text(2);
  r.spec_json = s.text(3);
  r.digest = s.text(4);
  r.points = s.int64(5);
  r.status = s.text(6);
  r.source = s.text(7);
  r.created_at = s.text(8);
  r.finished_at = s.opt_text(9);
  r.error = s.opt_text(10);
  r.results_digest = s.opt_text(11);
  return r;
}
}  // namespace

StudyStore::StudyStore(const std::string& path) : conn_(std::make_unique<Connection>(path, false)) {}
StudyStore::~StudyStore() = default;

std::int64_t StudyStore::create_study(const std::string& name, const std::string& kind, const std::string& spec_json,
                                      const std::string& digest, std::int64_t points, const std::string& source) {
  std::lock_guard lock(mutex_);
  static const std::string sql =
      std::string("INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at) "
                  "VALUES (?1, ?2, ?3, ?4, ?5, 'running', ?6, ") + kNow + ")";
  conn_->prepare(sql).bind(1, name).bind(2, kind).bind(3, spec_json).bind(4, digest).bind(5, points).bind(6, source).exec();
  return conn_->last_insert_rowid();
}

void StudyStore::attach_run(std::int64_t study_id, std::int64_t run_id, std::int64_t index, const std::string& point_json) {
  std::lock_guard lock(mutex_);
  conn_->prepare("UPDATE runs SET study_id = ?1, study_index = ?2, study_point = ?3 WHERE id = ?4")
      .bind(1, study_id)
      .bind(2, index)
      .bind(3, point_json)
      .bind(4, run_id)
      .exec();
}

int StudyStore::mark_interrupted() {
  std::lock_guard lock(mutex_);
  static const std::string sql =
      std::string("UPDATE studies SET status = 'interrupted', finished_at = ") + kNow + " WHERE status = 'running'";
  conn_->prepare(sql).exec();
  return conn_->changes();
}

std::optional<StudyRow> StudyStore::get_study(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto s = conn_->prepare("SELECT " + kStudyColumns + " FROM studies WHERE id = ?1");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_study(s);
}

std::vector<StudyRow> StudyStore::list_studies(std::int64_t limit) {
  std::lock_guard lock(mutex_);
  auto s = conn_->prepare("SELECT " + kStudyColumns + " FROM studies ORDER BY id DESC LIMIT ?1");
  s.bind(1, limit);
  std::vector<StudyRow> out;
  while (s.step()) out.push_back(read_study(s));
  return out;
}

std::vector<StudyRunRow> StudyStore::study_runs(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto s = conn_->prepare(
      "SELECT r.id, r.study_index, r.study_point, r.status, r.metrics, r.error, "
      "EXISTS (SELECT 1 FROM traces t WHERE t.run_id = r.id) FROM runs r WHERE r.study_id = ?1 ORDER BY r.study_index");
  s.bind(1, id);
  std::vector<StudyRunRow> out;
  while (s.step()) {
    StudyRunRow r;
    r.run_id = s.int64(0);
    r.index = s.int64(1);
    r.point_json = s.text(2);
    r.status = s.text(3);
    r.metrics_json = s.opt_text(4);
    r.error = s.opt_text(5);
    r.has_trace = s.int64(6) != 0;
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace pealab::db

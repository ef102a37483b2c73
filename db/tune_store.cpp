#include "db/tune_store.hpp"

#include "db/sqlite.hpp"

namespace pealab::db {

namespace {
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";
const std::string kColumns =
    "id, controller, budget, seed, scenarios, stage, preset, status, evaluations, best_cost, paper_cost, params, "
    "history, preset_saved, error, created_at, started_at, finished_at, options, margins";

TuneJobRow read_job(const Statement& s) {
  TuneJobRow r;
  r.id = s.int64(0);
  r.controller = s.text(1);
  r.budget = s.int64(2);
  r.seed = s.int64(3);
  r.scenarios_json = s.text(4);
  r.stage = s.text(5);
  r.preset = s.text(6);
  r.status = s.text(7);
  r.evaluations = s.int64(8);
  r.best_cost = s.opt_real(9);
  r.paper_cost = s.opt_real(10);
  r.params_json = s.opt_text(11);
  r.history_json = s.text(12);
  r.preset_saved = s.int64(13) != 0;
  r.error = s.opt_text(14);
  r.created_at = s.text(15);
  r.started_at = s.opt_text(16);
  r.finished_at = s.opt_text(17);
  r.options_json = s.text(18);
  r.margins_json = s.opt_text(19);
  return r;
}
}  // namespace

TuneStore::TuneStore(const std::string& path) : conn_(std::make_unique<Connection>(path, false)) {}
TuneStore::~TuneStore() = default;

std::int64_t TuneStore::create_job(const NewTuneJob& j) {
  std::lock_guard lock(mutex_);
  static const std::string sql =
      std::string("INSERT INTO tune_jobs (controller, budget, seed, scenarios, stage, preset, status, created_at, options) "
                  "VALUES (?1, ?2, ?3, ?4, ?5, ?6, 'queued', ") + kNow + ", ?7)";
  conn_->prepare(sql).bind(1, j.controller).bind(2, j.budget).bind(3, j.seed).bind(4, j.scenarios_json)
      .bind(5, j.stage).bind(6, j.preset).bind(7, j.options_json).exec();
  return conn_->last_insert_rowid();
}

void TuneStore::start_job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  static const std::string sql =
      std::string("UPDATE tune_jobs SET status = 'running', started_at = ") + kNow + " WHERE id = ?1 AND status = 'queued'";
  conn_->prepare(sql).bind(1, id).exec();
}

void TuneStore::save_progress(std::int64_t id, const TuneJobProgress& p) {
  std::lock_guard lock(mutex_);
  conn_->prepare("UPDATE tune_jobs SET evaluations = ?1, best_cost = ?2, paper_cost = ?3, params = ?4, history = ?5 "
                 "WHERE id = ?6 AND status = 'running'")
      .bind(1, p.evaluations).bind(2, p.best_cost).bind(3, p.paper_cost).bind(4, p.params_json).bind(5, p.history_json)
      .bind(6, id).exec();
}

void TuneStore::finish_job(std::int64_t id, const std::string& status, const TuneJobProgress& p, bool preset_saved,
                           const std::optional<std::string>& error) {
  std::lock_guard lock(mutex_);
  static const std::string sql =
      std::string("UPDATE tune_jobs SET status = ?1, evaluations = ?2, best_cost = ?3, paper_cost = ?4, params = ?5, "
                  "history = ?6, preset_saved = ?7, error = ?8, margins = ?10, finished_at = ") + kNow +
      " WHERE id = ?9 AND status IN ('queued', 'running')";
  conn_->prepare(sql).bind(1, status).bind(2, p.evaluations).bind(3, p.best_cost).bind(4, p.paper_cost)
      .bind(5, p.params_json).bind(6, p.history_json).bind(7, preset_saved ? 1 : 0).bind(8, error).bind(9, id)
      .bind(10, p.margins_json).exec();
}

int TuneStore::mark_interrupted() {
  std::lock_guard lock(mutex_);
  static const std::string sql = std::string("UPDATE tune_jobs SET status = 'interrupted', finished_at = ") + kNow +
                                 " WHERE status IN ('queued', 'running')";
  conn_->prepare(sql).exec();
  return conn_->changes();
}

std::optional<TuneJobRow> TuneStore::get_job(std::int64_t id) {
  std::lock_guard lock(mutex_);
  auto s = conn_->prepare("SELECT " + kColumns + " FROM tune_jobs WHERE id = ?1");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_job(s);
}

std::vector<TuneJobRow> TuneStore::list_jobs(std::int64_t limit) {
  std::lock_guard lock(mutex_);
  auto s = conn_->prepare("SELECT " + kColumns + " FROM tune_jobs ORDER BY id DESC LIMIT ?1");
  s.bind(1, limit);
  std::vector<TuneJobRow> out;
  while (s.step()) out.push_back(read_job(s));
  return out;
}

}  // namespace pealab::db

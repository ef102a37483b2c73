// RunStore: suites listed and deleted as a whole, and named presets. Kept
// apart from run_store.cpp (the run life cycle). Every statement goes through the writer
// connection: these tables are tiny and written by hand, never on a hot path.
#include "db/run_store.hpp"
#include "db/run_store_write.hpp"
#include "db/sqlite.hpp"

namespace pealab::db {

namespace {
constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";
}

std::vector<SuiteListRow> RunStore::list_suites() {
  std::lock_guard lock(writer_mutex_);
  auto s = writer_->prepare(
      "SELECT s.id, s.kind, s.gains, s.created_at, COUNT(r.id), "
      "COALESCE(SUM(r.status IN ('queued', 'running')), 0) "
      "FROM suites s LEFT JOIN runs r ON r.suite_id = s.id GROUP BY s.id ORDER BY s.id DESC");
  std::vector<SuiteListRow> out;
  while (s.step()) out.push_back({s.int64(0), s.text(1), s.text(2), s.text(3), s.int64(4), s.int64(5)});
  return out;
}

RemoveResult RunStore::remove_suite(std::int64_t id) {
  const RemoveResult result = write(
      [&](Connection& c) {
        Transaction tx(c);
        {
          auto s = c.prepare("SELECT id FROM suites WHERE id = ?1");
          s.bind(1, id);
          if (!s.step()) return RemoveResult::kNotFound;
        }
        {
          auto s = c.prepare("SELECT COUNT(*) FROM runs WHERE suite_id = ?1 AND status IN ('queued', 'running')");
          s.bind(1, id);
          s.step();
          if (s.int64(0) > 0) return RemoveResult::kActive;
        }
        c.prepare("DELETE FROM runs WHERE suite_id = ?1").bind(1, id).exec();  // traces, events cascade
        c.prepare("DELETE FROM suites WHERE id = ?1").bind(1, id).exec();
        tx.commit();
        return RemoveResult::kRemoved;
      },
      Need::kFinal);
  if (result == RemoveResult::kRemoved) {
    std::lock_guard lock(writer_mutex_);
    give_back_space_locked();
  }
  return result;
}

RemoveResult RunStore::remove_study(std::int64_t id) {
  const RemoveResult result = write(
      [&](Connection& c) {
        Transaction tx(c);
        {
          auto s = c.prepare("SELECT status FROM studies WHERE id = ?1");
          s.bind(1, id);
          if (!s.step()) return RemoveResult::kNotFound;
        }
        {
          auto s = c.prepare("SELECT COUNT(*) FROM runs WHERE study_id = ?1 AND status IN ('queued', 'running')");
          s.bind(1, id);
          s.step();
          if (s.int64(0) > 0) return RemoveResult::kActive;
        }
        c.prepare("DELETE FROM runs WHERE study_id = ?1").bind(1, id).exec();  // traces, events cascade
        c.prepare("DELETE FROM studies WHERE id = ?1").bind(1, id).exec();
        tx.commit();
        return RemoveResult::kRemoved;
      },
      Need::kFinal);
  if (result == RemoveResult::kRemoved) {
    std::lock_guard lock(writer_mutex_);
    give_back_space_locked();
  }
  return result;
}

void RunStore::end_study(std::int64_t id, const std::string& status, const std::optional<std::string>& error) {
  static const std::string sql = std::string("UPDATE studies SET status = ?1, error = ?3, finished_at = ") + kNow +
                                 " WHERE id = ?2 AND status = 'running'";
  write([&](Connection& c) { c.prepare(sql).bind(1, status).bind(2, id).bind(3, error).exec(); }, Need::kFinal);
}

ImportResult RunStore::import_study(const NewStudy& st, const std::vector<StudyPointRow>& points) {
  return write(
      [&](Connection& c) {
        Transaction tx(c);
        {
          auto s = c.prepare("SELECT id, results_digest FROM studies WHERE source = 'merge' AND digest = ?1 ORDER BY id LIMIT 1");
          s.bind(1, st.digest);
          if (s.step()) {
            const auto found = s.opt_text(1);
            const bool same = !found || !st.results_digest || *found == *st.results_digest;
            return ImportResult{s.int64(0), same ? ImportOutcome::kAlreadyStored : ImportOutcome::kConflict};
          }
        }
        static const std::string sql =
            std::string("INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at, finished_at, "
                        "error, results_digest) VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ") +
            kNow + ", " + kNow + ", ?8, ?9)";
        c.prepare(sql)
            .bind(1, st.name)
            .bind(2, st.kind)
            .bind(3, st.spec_json)
            .bind(4, st.digest)
            .bind(5, st.points)
            .bind(6, st.status)
            .bind(7, st.source)
            .bind(8, st.error)
            .bind(9, st.results_digest)
            .exec();
        const std::int64_t id = c.last_insert_rowid();
        for (const auto& p : points) {
          NewRun run = p.run;
          run.study_id = id;
          const std::int64_t run_id = insert_run(c, run);
          end_with_result(c, run_id, p.result);
          insert_event(c, run_id, std::nullopt, "status", p.result.final_event_json);
        }
        tx.commit();
        return ImportResult{id, ImportOutcome::kStored};
      },
      Need::kNewWork);
}

void RunStore::save_preset(const std::string& name, const std::string& controller, const std::string& params_json,
                           std::optional<std::int64_t> tune_job) {
  static const std::string sql =
      std::string("INSERT INTO presets (name, controller, params, created_at, tune_job) VALUES (?1, ?2, ?3, ") + kNow +
      ", ?4) ON CONFLICT (name) DO UPDATE SET controller = excluded.controller, params = excluded.params, "
      "created_at = excluded.created_at, tune_job = excluded.tune_job";
  write([&](Connection& c) { c.prepare(sql).bind(1, name).bind(2, controller).bind(3, params_json).bind(4, tune_job).exec(); },
        Need::kNewWork);
}

std::optional<PresetRow> RunStore::get_preset(const std::string& name) {
  std::lock_guard lock(writer_mutex_);
  auto s = writer_->prepare("SELECT name, controller, params, created_at, tune_job FROM presets WHERE name = ?1");
  s.bind(1, name);
  if (!s.step()) return std::nullopt;
  return PresetRow{s.text(0), s.text(1), s.text(2), s.text(3), s.opt_int64(4)};
}

std::vector<PresetRow> RunStore::list_presets() {
  std::lock_guard lock(writer_mutex_);
  auto s = writer_->prepare("SELECT name, controller, params, created_at, tune_job FROM presets ORDER BY name");
  std::vector<PresetRow> out;
  while (s.step()) out.push_back({s.text(0), s.text(1), s.text(2), s.text(3), s.opt_int64(4)});
  return out;
}

bool RunStore::remove_preset(const std::string& name) {
  return write(
      [&](Connection& c) {
        c.prepare("DELETE FROM presets WHERE name = ?1").bind(1, name).exec();
        return c.changes() > 0;
      },
      Need::kFinal);
}


}  // namespace pealab::db

// The migrations build the schema that db/schema.sql describes, table by table and column by
// column, and they are numbered without gaps.
#include <gtest/gtest.h>

#include <map>

#include "db/migrations.hpp"
#include "db/run_store.hpp"
#include "db/tune_store.hpp"
#include "db/sqlite.hpp"
#include "temp_db.hpp"

using namespace pealab::db;

namespace {

// A structural description of a schema: per table its columns (name, type, notnull, default,
// pk), foreign keys and indexes, in a form that does not depend on how the DDL was spelled.
std::map<std::string, std::string> describe(Connection& c) {
  std::map<std::string, std::string> out;
  std::vector<std::string> tables;
  {
    auto s = c.prepare("SELECT name FROM sqlite_master WHERE type = 'table' AND name NOT LIKE 'sqlite_%' ORDER BY name");
    while (s.step()) tables.push_back(s.text(0));
  }
  for (const auto& t : tables) {
    std::string d;
    {
      auto s = c.prepare("SELECT name, type, \"notnull\", dflt_value, pk FROM pragma_table_info(?1) ORDER BY name");
      s.bind(1, t);
      while (s.step())
        d += "col " + s.text(0) + " " + s.text(1) + " nn=" + s.text(2) + " def=" + s.text(3) + " pk=" + s.text(4) + "\n";
    }
    {
      auto s = c.prepare("SELECT \"table\", \"from\", \"to\", on_delete FROM pragma_foreign_key_list(?1) ORDER BY \"from\"");
      s.bind(1, t);
      while (s.step()) d += "fk " + s.text(1) + " -> " + s.text(0) + "." + s.text(2) + " " + s.text(3) + "\n";
    }
    {
      auto s = c.prepare(
          "SELECT il.name, il.\"unique\", group_concat(ii.name, ',') FROM pragma_index_list(?1) il, "
          "pragma_index_info(il.name) ii GROUP BY il.name ORDER BY il.\"unique\", group_concat(ii.name, ',')");
      s.bind(1, t);
      // Automatic indexes (UNIQUE constraints) have generated names: describe them by columns.
      while (s.step()) {
        const std::string name = s.text(0).rfind("sqlite_autoindex", 0) == 0 ? "(auto)" : s.text(0);
        d += "index " + name + " unique=" + s.text(1) + " on " + s.text(2) + "\n";
      }
    }
    {
      auto s = c.prepare("SELECT sql FROM sqlite_master WHERE type = 'table' AND name = ?1");
      s.bind(1, t);
      s.step();
      // CHECK constraints live only in the DDL text: keep them, whitespace-normalised.
      std::string sql = s.text(0), checks;
      for (std::size_t p = sql.find("CHECK"); p != std::string::npos; p = sql.find("CHECK", p + 1)) {
        int depth = 0;
        std::size_t q = sql.find('(', p);
        std::size_t e = q;
        for (; e < sql.size(); ++e) {
          if (sql[e] == '(') ++depth;
          if (sql[e] == ')' && --depth == 0) break;
        }
        std::string ck;
        for (char ch : sql.substr(q, e - q + 1))
          if (ch != ' ' && ch != '\n') ck += ch;
        checks += "check " + ck + "\n";
      }
      d += checks;
    }
    out[t] = d;
  }
  return out;
}

}  // namespace

// Numbers are assigned per branch (see db/embed_sql.cmake): increasing and unique, from 1.
TEST(Migrations, NumberedInIncreasingOrder) {
  ASSERT_GT(kMigrationCount, 0u);
  EXPECT_EQ(kMigrations[0].version, 1);
  for (std::size_t i = 1; i < kMigrationCount; ++i) EXPECT_GT(kMigrations[i].version, kMigrations[i - 1].version);
  EXPECT_EQ(RunStore::latest_schema_version(), kMigrations[kMigrationCount - 1].version);
}

TEST(Migrations, BuildTheSchemaOfSchemaSql) {
  pealab::test::TempDb tmp;
  { RunStore store(tmp.path("migrated.db")); EXPECT_EQ(store.schema_version(), RunStore::latest_schema_version()); }
  Connection migrated(tmp.path("migrated.db"), false);
  Connection direct(tmp.path("direct.db"), true);
  direct.exec_script(kSchemaSql);
  const auto a = describe(migrated), b = describe(direct);
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [table, d] : b) {
    ASSERT_TRUE(a.count(table)) << "schema.sql has table " << table << " that the migrations do not create";
    EXPECT_EQ(a.at(table), d) << "table " << table << " differs between migrations and schema.sql";
  }
}

TEST(Migrations, UpgradeFromVersionOneKeepsRuns) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  {
    Connection c(path, true);
    c.exec_script("BEGIN;");
    c.exec_script(kMigrations[0].sql);
    c.exec_script("PRAGMA user_version = 1; COMMIT;");
    c.exec_script(
        "INSERT INTO runs (name, status, pace, controller, backend, config, dt, total_steps, created_at, version) "
        "VALUES ('old', 'completed', 'fast', 'open_loop', 'sim', '{}', 0.0002, 10, '2026-01-01T00:00:00.000Z', '0.0.1')");
  }
  RunStore store(path);
  EXPECT_EQ(store.schema_version(), RunStore::latest_schema_version());
  auto run = store.get_run(1);
  ASSERT_TRUE(run);
  EXPECT_EQ(run->name, "old");
  EXPECT_FALSE(run->suite_id);
}

// 0005 rebuilds runs and events (a wider CHECK): the rows, their traces and events survive
// (foreign keys are off while it runs, so DROP TABLE runs cascades nowhere), and the new status
// `faulted`, event kind `estop`, `stage` and `timing` columns work.
TEST(Migrations, StagesRebuildKeepsTracesAndEvents) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  {
    Connection c(path, true);
    for (std::size_t i = 0; i < 4; ++i) {
      c.exec_script("BEGIN;");
      c.exec_script(kMigrations[i].sql);
      c.exec_script(("PRAGMA user_version = " + std::to_string(i + 1) + "; COMMIT;").c_str());
    }
    c.exec_script(
        "INSERT INTO runs (name, status, pace, controller, backend, config, dt, total_steps, created_at, version) "
        "VALUES ('old', 'completed', 'fast', 'open_loop', 'sim', '{}', 0.0002, 10, '2026-01-01T00:00:00.000Z', '0.0.1');"
        "INSERT INTO traces (run_id, idx, channel, dt, samples, data) VALUES (1, 0, 't', 0.0002, 1, x'0000000000000000');"
        "INSERT INTO events (run_id, t, kind, payload, created_at) VALUES (1, NULL, 'status', '{}', '2026-01-01');");
  }
  RunStore store(path);
  ASSERT_GE(store.schema_version(), 5);
  EXPECT_EQ(store.channels(1).size(), 1u);
  EXPECT_EQ(store.events(1).size(), 1u);
  NewRun r;
  r.name = "on a stage";
  r.controller = "open_loop";
  r.backend = "stage";
  r.stage = "bench-1";
  r.config_json = "{}";
  const auto id = store.create_run(r);
  ASSERT_TRUE(store.start_run(id));
  store.append_event(id, std::nullopt, "estop", "{\"reason\":\"emergency stop\"}");
  RunResult res;
  res.status = "faulted";
  res.error = "emergency stop";
  res.metrics_json = "{}";
  res.timing_json = "{\"overruns\":0}";
  ASSERT_TRUE(store.save_result(id, res));
  const auto row = store.get_run(id);
  EXPECT_EQ(row->status, "faulted");
  EXPECT_EQ(row->stage, "bench-1");
  EXPECT_EQ(row->timing_json, "{\"overruns\":0}");
  EXPECT_TRUE(is_terminal_status("faulted"));
  EXPECT_EQ(store.remove_run(id), RemoveResult::kRemoved);
}

TEST(Migrations, RefusesANewerDatabase) {
  pealab::test::TempDb tmp;
  { Connection c(tmp.path(), true); c.exec_script("PRAGMA user_version = 999;"); }
  EXPECT_THROW(RunStore store(tmp.path()), DbError);
}

// 0009 adds tune_jobs: a database at version 8 upgrades (its studies kept), and a job left queued
// or running by a stopped server is marked interrupted at the next start, keeping its progress.
TEST(Migrations, TuneJobsFromVersionEightAndInterruptedAtRestart) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  {
    Connection c(path, true);
    for (std::size_t i = 0; i < 8; ++i) {
      c.exec_script("BEGIN;");
      c.exec_script(kMigrations[i].sql);
      c.exec_script(("PRAGMA user_version = " + std::to_string(i + 1) + "; COMMIT;").c_str());
    }
    c.exec_script(
        "INSERT INTO studies (name, kind, spec, digest, points, status, created_at) "
        "VALUES ('old', 'grid', '{}', 'x', 1, 'completed', '2026-01-01T00:00:00.000Z')");
  }
  RunStore store(path);
  ASSERT_GE(store.schema_version(), 9);
  TuneStore jobs(path);
  NewTuneJob n{"pid_dob", 40, 1, "[\"sine_1hz\"]", "nominal", "mine"};
  const auto running = jobs.create_job(n);
  const auto queued = jobs.create_job(n);
  const auto done = jobs.create_job(n);
  jobs.start_job(running);
  TuneJobProgress p;
  p.evaluations = 2;
  p.best_cost = -1.5;
  p.history_json = "[-1.0,-1.5]";
  jobs.save_progress(running, p);
  jobs.start_job(done);
  jobs.finish_job(done, "completed", p, true, std::nullopt);
  EXPECT_EQ(jobs.mark_interrupted(), 2);
  EXPECT_EQ(jobs.get_job(running)->status, "interrupted");
  EXPECT_EQ(jobs.get_job(running)->evaluations, 2);
  EXPECT_EQ(jobs.get_job(running)->history_json, "[-1.0,-1.5]");
  EXPECT_EQ(jobs.get_job(queued)->status, "interrupted");
  EXPECT_EQ(jobs.get_job(done)->status, "completed");
  EXPECT_TRUE(jobs.get_job(done)->preset_saved);
  // An ended job stays as it ended.
  jobs.finish_job(done, "failed", TuneJobProgress{}, false, std::string("late"));
  EXPECT_EQ(jobs.get_job(done)->status, "completed");
  Connection c(path, false);
  auto s = c.prepare("SELECT count(*) FROM studies");
  ASSERT_TRUE(s.step());
  EXPECT_EQ(s.int64(0), 1);
  EXPECT_THROW(c.exec_script("UPDATE tune_jobs SET status = 'bogus'"), DbError);
}

// 0012 rebuilds `studies` (a wider status CHECK, error, results_digest): the rows and the runs'
// links to them survive, the new status is allowed, and a merged spec is unique.
TEST(Migrations, StudyOutcomesKeepStudiesAndTheirRuns) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  std::size_t upto = 0;
  while (upto < kMigrationCount && kMigrations[upto].version < 12) ++upto;
  {
    Connection c(path, true);
    c.exec_script("PRAGMA foreign_keys = OFF;");
    for (std::size_t i = 0; i < upto; ++i) {
      c.exec_script("BEGIN;");
      c.exec_script(kMigrations[i].sql);
      c.exec_script(("PRAGMA user_version = " + std::to_string(kMigrations[i].version) + "; COMMIT;").c_str());
    }
    c.exec_script("PRAGMA foreign_keys = ON;");
    c.exec_script(
        "INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at) "
        "VALUES ('old', 'grid', '{}', 'abc', 1, 'completed', 'merge', '2026-01-01T00:00:00.000Z');"
        "INSERT INTO runs (name, status, pace, controller, backend, config, dt, total_steps, created_at, version, "
        "study_id, study_index, study_point) VALUES ('p', 'completed', 'fast', 'pid_dob', 'sim', '{}', 0.0002, 1, "
        "'2026-01-01T00:00:00.000Z', '0.1.0', 1, 0, '{}');");
  }
  RunStore store(path);
  ASSERT_GE(store.schema_version(), 12);
  Connection c(path, false);
  {
    auto s = c.prepare("SELECT s.name, r.study_index FROM runs r JOIN studies s ON s.id = r.study_id");
    ASSERT_TRUE(s.step());
    EXPECT_EQ(s.text(0), "old");
    EXPECT_EQ(s.int64(1), 0);
  }
  c.exec_script("UPDATE studies SET status = 'completed_with_failures', error = 'x', results_digest = 'r' WHERE id = 1");
  EXPECT_THROW(c.exec_script("UPDATE studies SET status = 'bogus'"), DbError);
  // The old merge (no results_digest then) is not held to the unique index; new ones are.
  c.exec_script("INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at) "
                "VALUES ('old again', 'grid', '{}', 'abc', 1, 'completed', 'merge', '2026-01-01T00:00:00.000Z')");
  EXPECT_THROW(c.exec_script("INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at, "
                             "results_digest) VALUES ('new', 'grid', '{}', 'abc', 1, 'completed', 'merge', "
                             "'2026-01-01T00:00:00.000Z', 'r')"),
               DbError);
}

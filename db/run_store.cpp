#include "db/run_store.hpp"

#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <bit>
#include <cstring>
#include <stdexcept>

#include "db/db_files.hpp"
#include "db/integrity_watch.hpp"
#include "db/migrations.hpp"
#include "db/run_store_write.hpp"
#include "db/sqlite.hpp"
#include "db/trace_codec.hpp"
#include "db/trace_rows.hpp"

namespace pealab::db {

namespace {

constexpr const char* kNow = "strftime('%Y-%m-%dT%H:%M:%fZ', 'now')";

// Traces are stored as little-endian float64 on every host.
void from_le_bytes(const std::byte* p, std::size_t n_values, std::vector<double>& out) {
  out.resize(n_values);
  if constexpr (std::endian::native == std::endian::little) {
    if (n_values) std::memcpy(out.data(), p, n_values * sizeof(double));
  } else {
    for (std::size_t i = 0; i < n_values; ++i) {
      std::uint64_t u = 0;
      for (int b = 0; b < 8; ++b) u |= std::uint64_t(std::to_integer<unsigned>(p[i * 8 + b])) << (8 * b);
      std::memcpy(&out[i], &u, 8);
    }
  }
}

// Fixed SQL texts, so each is prepared once per connection.
// Provenance, note and tags (char(31) between tags: a tag holds no control character).
const std::string kMetaColumns =
    "preset, tune_job, note, (SELECT group_concat(tag, char(31)) FROM run_tags WHERE run_id = runs.id)";
const std::string kRunColumns =
    "id, name, scenario, status, pace, controller, backend, config, dt, total_steps, steps_done, created_at, "
    "started_at, finished_at, metrics, error, version, suite_id, finals, events_dropped, stage, timing, plugin_file, "
    "plugin_sha256, " + kMetaColumns;
// The list view needs no config (it can be megabytes): NULL in its place.
const std::string kListColumns =
    "id, name, scenario, status, pace, controller, backend, NULL, dt, total_steps, steps_done, created_at, "
    "started_at, finished_at, metrics, error, version, suite_id, finals, events_dropped, stage, NULL, plugin_file, "
    "plugin_sha256, " + kMetaColumns;

bool file_system_read_only(const std::string& path) {
  struct statvfs vfs {};
  return ::statvfs(path.c_str(), &vfs) == 0 && (vfs.f_flag & ST_RDONLY);
}

// A stopped run always says why: without a reason given, the one its last stop event recorded
// ("requested" by POST /api/runs/{id}/stop, a study's stop, shutdown).
std::optional<std::string> with_stop_reason(Connection& c, std::int64_t id, const std::string& status,
                                            const std::optional<std::string>& given) {
  if (status != "stopped" || (given && !given->empty())) return given;
  auto s = c.prepare(
      "SELECT json_extract(payload, '$.reason') FROM events WHERE run_id = ?1 AND kind = 'stop' ORDER BY id DESC LIMIT 1");
  s.bind(1, id);
  const std::optional<std::string> reason = s.step() ? s.opt_text(0) : std::nullopt;
  if (!reason || reason->empty()) return std::string("stopped: no reason was recorded");
  return *reason == "requested" ? std::string("stopped by request") : "stopped: " + *reason;
}

RunRow read_run(const Statement& s) {
  RunRow r;
  r.id = s.int64(0);
  r.name = s.text(1);
  r.scenario = s.text(2);
  r.status = s.text(3);
  r.pace = s.text(4);
  r.controller = s.text(5);
  r.backend = s.text(6);
  r.config_json = s.text(7);
  r.dt = s.real(8);
  r.total_steps = s.int64(9);
  r.steps_done = s.int64(10);
  r.created_at = s.text(11);
  r.started_at = s.opt_text(12);
  r.finished_at = s.opt_text(13);
  r.metrics_json = s.opt_text(14);
  r.error = s.opt_text(15);
  r.version = s.text(16);
  r.suite_id = s.opt_int64(17);
  r.finals_json = s.opt_text(18);
  r.events_dropped = s.int64(19);
  r.stage = s.opt_text(20);
  r.timing_json = s.opt_text(21);
  r.plugin_file = s.opt_text(22);
  r.plugin_sha256 = s.opt_text(23);
  r.preset = s.opt_text(24);
  r.tune_job = s.opt_int64(25);
  r.note = s.text(26);
  const std::string tags = s.text(27);
  for (std::size_t i = 0; i < tags.size();) {
    const std::size_t j = std::min(tags.find('\x1f', i), tags.size());
    r.tags.push_back(tags.substr(i, j - i));
    i = j + 1;
  }
  std::sort(r.tags.begin(), r.tags.end());
  return r;
}

std::string status_payload(const std::string& status, const std::optional<std::string>& error) {
  // Statuses and errors are plain text; escape for a JSON string by hand (the store has no JSON lib).
  auto esc = [](const std::string& s) {
    std::string o;
    for (unsigned char ch : s) {
      if (ch == '"' || ch == '\\') {
        o += '\\';
        o += static_cast<char>(ch);
      } else if (ch < 0x20) {
        static const char* hex = "0123456789abcdef";
        o += "\\u00";
        o += hex[ch >> 4];
        o += hex[ch & 15];
      } else {
        o += static_cast<char>(ch);
      }
    }
    return o;
  };
  std::string p = "{\"status\":\"" + esc(status) + "\"";
  if (error) p += ",\"error\":\"" + esc(*error) + "\"";
  return p + "}";
}

}  // namespace

bool valid_sort_key(const std::string& key) {
  return key == "created_at" || key == "name" || key == "e_rms" || key == "e_rl" || key == "e_max";
}

bool is_terminal_status(const std::string& s) {
  for (std::size_t i = 2; i < kRunStatuses.size(); ++i)
    if (kRunStatuses[i] == s) return true;
  return false;
}

struct RunStore::Reader {
  std::mutex mutex;
  std::unique_ptr<Connection> conn;
};

class RunStore::Lease {
 public:
  Lease(Reader& r, std::unique_lock<std::mutex> lock) : reader_(&r), lock_(std::move(lock)) {}
  Connection& operator*() const { return *reader_->conn; }
  Connection* operator->() const { return reader_->conn.get(); }

 private:
  Reader* reader_;
  std::unique_lock<std::mutex> lock_;
};

RunStore::Lease RunStore::reader() {
  // A free reader if there is one, else wait for the next in turn.
  for (auto& r : readers_) {
    std::unique_lock lock(r->mutex, std::try_to_lock);
    if (lock.owns_lock()) return Lease(*r, std::move(lock));
  }
  Reader& r = *readers_[next_reader_.fetch_add(1) % readers_.size()];
  return Lease(r, std::unique_lock(r.mutex));
}

RunStore::RunStore(const std::string& path, Options options)
    : options_(std::move(options)), path_(path), reserve_path_(path + ".reserve") {
  const auto t0 = std::chrono::steady_clock::now();
  open();
  if (options_.integrity_check_s > 0) {
    // The open checked the file (quick_check): that is the first report; the watch goes on.
    IntegrityReport first;
    first.checked_at = utc_now();
    first.took_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    integrity_ = std::make_unique<IntegrityWatch>(path_, options_.integrity_check_s, first, [this](const std::string& report) {
      std::lock_guard lock(state_mutex_);
      degrade_locked("degraded", "the database is damaged (PRAGMA quick_check while serving: " + report +
                                     "): nothing more is stored; stop the server and restore the file from a backup");
    });
  }
}

void RunStore::open() {
  const std::string& path = path_;
  // Failures that mean "cannot write here now" (full disk, read-only file or file system, no
  // room for the WAL index) open the store read-only; damage or a newer schema stay fatal.
  const auto recoverable = [](const DbError& e) {
    const int c = e.code() & 0xff;
    return c == SQLITE_FULL || c == SQLITE_IOERR || c == SQLITE_CANTOPEN || c == SQLITE_READONLY;
  };
  try {
    open_writable();
    return;
  } catch (const DbError& e) {
    if (!recoverable(e)) throw;
    std::string why = e.what();
    // A full disk at start: give the reserve back and try once more.
    if (remove_file(reserve_path_)) {
      try {
        open_writable();
        return;
      } catch (const DbError& again) {
        if (!recoverable(again)) throw;
        why = again.what();
      }
    }
    readers_.clear();
    writer_.reset();
    const bool ro_file = ::access(path.c_str(), W_OK) != 0 || file_system_read_only(path);
    open_read_only(ro_file ? "the database file '" + path + "' is read-only (file permissions or a read-only file system)"
                           : "the database '" + path + "' cannot be written (is the disk full?): " + why);
  }
}

void RunStore::open_writable() {
  const std::string& path = path_;
  writer_ = std::make_unique<Connection>(path, true);
  Connection& w = *writer_;
  if (auto id = identity_of(path)) {
    dev_ = id->dev;
    ino_ = id->ino;
  }
  check_integrity(w);
  const int have = schema_version_of(w);
  if (w.read_only()) {
    if (have < latest_schema_version())
      throw DbError(SQLITE_ERROR, "database '" + path + "' is read-only and needs migrations to schema " +
                                      std::to_string(latest_schema_version()) + " (it has " + std::to_string(have) +
                                      "); make it writable once");
    throw DbError(SQLITE_READONLY, "the database file is read-only");
  }
  prepare_writer(have);
  open_readers(static_cast<int>(Connection::Mode::kReadWrite));
  std::lock_guard state(state_mutex_);
  space_problem_locked();  // holds the reserve if there is room for it; says "disk full" if not
}

void RunStore::check_integrity(Connection& w) {
  const int have = schema_version_of(w);
  if (have > latest_schema_version())
    throw DbError(SQLITE_ERROR, "database '" + path_ + "' has schema version " + std::to_string(have) +
                                    ", newer than this pealab (" + std::to_string(latest_schema_version()) + ")");
  // Damage found at start is loud: better no server than one that serves a broken file.
  auto s = w.prepare("PRAGMA quick_check");
  std::string report;
  while (s.step())
    if (s.text(0) != "ok") report += (report.empty() ? "" : "; ") + s.text(0);
  if (!report.empty())
    throw DbError(SQLITE_CORRUPT, "database '" + path_ + "' is damaged (PRAGMA quick_check: " + report.substr(0, 400) +
                                      "); restore it from a backup or move it away");
}

int RunStore::schema_version_of(Connection& c) {
  auto s = c.prepare("PRAGMA user_version");
  s.step();
  return static_cast<int>(s.int64(0));
}

void RunStore::prepare_writer(int have) {
  Connection& w = *writer_;
  // A new file gets incremental auto-vacuum before its first table; older ones get it below.
  if (have == 0) w.exec_script("PRAGMA auto_vacuum = INCREMENTAL;");
  // WAL: readers never block the writer; synchronous=NORMAL in WAL keeps the database consistent
  // after a crash of the process or the OS (a power cut may lose the last commits, never corrupt).
  {
    auto s = w.prepare("PRAGMA journal_mode = WAL");
    s.step();
    if (s.text(0) != "wal") throw DbError(SQLITE_ERROR, "cannot switch '" + path_ + "' to WAL mode");
  }
  w.exec_script("PRAGMA synchronous = NORMAL;");
  // Bounded WAL: checkpoint every wal_autocheckpoint pages, truncate to journal_size_limit after.
  w.exec_script(("PRAGMA journal_size_limit = " + std::to_string(options_.journal_size_limit) + ";").c_str());
  w.exec_script(("PRAGMA wal_autocheckpoint = " + std::to_string(options_.wal_autocheckpoint) + ";").c_str());

  // Migrations that rebuild a table (0005) need foreign keys off: DROP TABLE would otherwise
  // cascade into the tables that reference it (lang_altertable.html, step 1). The pragma is a
  // no-op inside a transaction, so it is set around them; foreign_key_check runs before each commit.
  w.exec_script("PRAGMA foreign_keys = OFF;");
  for (std::size_t i = 0; i < kMigrationCount; ++i) {
    const Migration& m = kMigrations[i];
    if (m.version <= have) continue;
    // Each migration and its version bump commit together, or not at all.
    w.exec_script("BEGIN IMMEDIATE;");
    try {
      w.exec_script(m.sql);
      {
        auto fk = w.prepare("PRAGMA foreign_key_check");
        if (fk.step()) throw DbError(SQLITE_CONSTRAINT, "foreign key check failed in table " + fk.text(0));
      }
      w.exec_script(("PRAGMA user_version = " + std::to_string(m.version) + ";").c_str());
      w.exec_script("COMMIT;");
    } catch (const DbError& e) {
      w.exec_script("ROLLBACK;");
      throw DbError(e.code(), std::string("migration ") + m.file + " failed: " + e.what());
    }
  }
  w.exec_script("PRAGMA foreign_keys = ON;");
  // Databases made before 0004 have no auto-vacuum: deleted runs left free pages that never went
  // back to the file system. Switching needs one VACUUM (a rewrite, up to the file's size again on
  // disk while it runs); when it cannot run now (disk full) the next start tries again.
  std::int64_t mode = 0;
  {
    auto s = w.prepare("PRAGMA auto_vacuum");
    s.step();
    mode = s.int64(0);
  }
  if (mode != 2) {
    const auto before = file_bytes(path_);
    try {
      w.exec_script("PRAGMA auto_vacuum = INCREMENTAL; VACUUM;");
      startup_note_ = "one-time VACUUM enabled incremental auto-vacuum (" + std::to_string(before) + " -> " +
                      std::to_string(file_bytes(path_)) + " bytes)";
    } catch (const DbError& e) {
      startup_note_ = std::string("VACUUM to enable incremental auto-vacuum failed (retried at the next start): ") +
                      e.what();
    }
  }
}

void RunStore::open_readers(int mode_int) {
  const auto mode = static_cast<Connection::Mode>(mode_int);
  readers_.clear();
  const int n = std::max(1, options_.readers);
  for (int i = 0; i < n; ++i) {
    auto r = std::make_unique<Reader>();
    r->conn = std::make_unique<Connection>(path_, mode);
    if (mode == Connection::Mode::kReadWrite) r->conn->exec_script("PRAGMA query_only = ON;");
    readers_.push_back(std::move(r));
  }
}

void RunStore::open_read_only(const std::string& reason) {
  status_ = "read_only";
  reason_ = reason;
  writable_ = false;
  // A WAL database whose WAL index cannot be created (read-only file system, full disk) is
  // opened immutable: what the last checkpoint wrote (a clean shutdown checkpoints everything).
  for (const auto mode : {Connection::Mode::kReadOnly, Connection::Mode::kImmutable}) {
    try {
      writer_ = std::make_unique<Connection>(path_, mode);
      if (auto id = identity_of(path_)) {
        dev_ = id->dev;
        ino_ = id->ino;
      }
      check_integrity(*writer_);
      if (schema_version_of(*writer_) < latest_schema_version())
        throw DbError(SQLITE_ERROR, "database '" + path_ + "' cannot be written (" + reason +
                                        ") and needs migrations to schema " + std::to_string(latest_schema_version()));
      open_readers(static_cast<int>(mode));
      return;
    } catch (const DbError& e) {
      if ((e.code() & 0xff) == SQLITE_CORRUPT || mode == Connection::Mode::kImmutable ||
          std::string(e.what()).find("needs migrations") != std::string::npos)
        throw;
    }
  }
}

StoreHealth RunStore::health() {
  StoreHealth h;
  {
    // Not the writer mutex: health answers while a large result is being written.
    std::lock_guard lock(state_mutex_);
    check_file_locked();
    h.status = status_;
    h.reason = reason_;
    if (writable_) {
      if (const std::string full = space_problem_locked(); !full.empty()) {
        h.status = "degraded";
        h.reason = full;
        h.accepts_work = false;
      }
    } else {
      h.accepts_work = false;
    }
  }
  h.free_bytes = free_bytes(path_);
  h.db_bytes = file_bytes(path_);
  h.wal_bytes = file_bytes(path_ + "-wal");
  h.reserve_bytes = file_bytes(reserve_path_);
  h.min_free_bytes = options_.reserve_bytes;
  if (integrity_) h.integrity = integrity_->report();
  return h;
}

bool RunStore::writable() {
  std::lock_guard lock(state_mutex_);
  check_file_locked();
  return writable_;
}

void RunStore::degrade_locked(std::string status, std::string reason) {
  if (status_ == "degraded") return;  // the first reason stays
  status_ = std::move(status);
  reason_ = std::move(reason);
  writable_ = false;
}

void RunStore::check_file_locked() {
  if (!writable_ && status_ != "ok") return;
  const auto now = identity_of(path_);
  if (!now)
    degrade_locked("degraded", "the database file '" + path_ +
                                   "' was deleted while the server was running: nothing more is stored; restart the "
                                   "server (with a good database file)");
  else if (now->dev != dev_ || now->ino != ino_)
    degrade_locked("degraded", "the database file '" + path_ +
                                   "' was replaced by another file while the server was running: nothing more is "
                                   "stored; restart the server");
}

RunStore::~RunStore() = default;

int RunStore::latest_schema_version() noexcept {
  return kMigrationCount == 0 ? 0 : kMigrations[kMigrationCount - 1].version;
}

int RunStore::schema_version() {
  std::lock_guard lock(writer_mutex_);
  return schema_version_of(*writer_);
}

void RunStore::insert_event(Connection& c, std::int64_t run_id, std::optional<double> t, const std::string& kind,
                            const std::string& payload_json) {
  static const std::string sql =
      std::string("INSERT INTO events (run_id, t, kind, payload, created_at) VALUES (?1, ?2, ?3, ?4, ") + kNow + ")";
  c.prepare(sql).bind(1, run_id).bind(2, t).bind(3, kind).bind(4, payload_json).exec();
}

std::int64_t RunStore::insert_run(Connection& c, const NewRun& r) {
  static const std::string sql =
      std::string("INSERT INTO runs (name, scenario, status, pace, controller, backend, config, dt, total_steps, "
                  "created_at, version, suite_id, stage, plugin_file, plugin_sha256, study_id, study_index, study_point, "
                  "preset, tune_job) VALUES (?1, ?2, 'queued', ?3, ?4, ?5, ?6, ?7, ?8, ") +
      kNow + ", ?9, ?10, ?11, ?12, ?13, ?14, ?15, ?16, ?17, (SELECT tune_job FROM presets WHERE name = ?17))";
  c.prepare(sql)
      .bind(1, r.name)
      .bind(2, r.scenario)
      .bind(3, r.pace)
      .bind(4, r.controller)
      .bind(5, r.backend)
      .bind(6, r.config_json)
      .bind(7, r.dt)
      .bind(8, r.total_steps)
      .bind(9, options_.version)
      .bind(10, r.suite_id)
      .bind(11, r.stage)
      .bind(12, r.plugin_file)
      .bind(13, r.plugin_sha256)
      .bind(14, r.study_id)
      .bind(15, r.study_index)
      .bind(16, r.study_point)
      .bind(17, r.preset)
      .exec();
  const std::int64_t id = c.last_insert_rowid();
  insert_event(c, id, std::nullopt, "status", status_payload("queued", std::nullopt));
  for (const auto& w : r.warnings) insert_event(c, id, std::nullopt, "warning", w);
  return id;
}

// The end of a queued or running run with its metrics (traces are written by the caller), in the
// caller's transaction. False if the run had already ended. An empty metrics_json stores NULL.
bool RunStore::end_with_result(Connection& c, std::int64_t id, const RunResult& r) {
  static const std::string upd =
      std::string("UPDATE runs SET status = ?2, error = ?3, metrics = ?4, e_rl = ?5, e_rms = ?6, e_max = ?7, "
                  "steps_done = ?8, finals = ?9, timing = ?10, finished_at = ") +
      kNow + " WHERE id = ?1 AND status IN ('queued', 'running')";
  const std::optional<std::string> error = with_stop_reason(c, id, r.status, r.error);
  auto s = c.prepare(upd);
  s.bind(1, id).bind(2, r.status).bind(3, error);
  if (r.metrics_json.empty()) s.bind_null(4);
  else s.bind(4, r.metrics_json);
  s.bind(5, r.e_rl).bind(6, r.e_rms).bind(7, r.e_max).bind(8, r.steps_done).bind(9, r.finals_json).bind(10, r.timing_json);
  s.exec();
  return c.changes() > 0;
}

std::int64_t RunStore::store_finished_run(const NewRun& run, const RunResult& result) {
  return write(
      [&](Connection& c) {
        Transaction tx(c);
        const std::int64_t id = insert_run(c, run);
        end_with_result(c, id, result);
        insert_event(c, id, std::nullopt, "status", result.final_event_json);
        tx.commit();
        return id;
      },
      Need::kNewWork);
}

int RunStore::mark_interrupted(const std::string& reason) {
  if (!writable()) return 0;  // read-only: nothing can be marked (stop/delete still work later)
  return write(
      [&](Connection& c) {
        Transaction tx(c);
        std::vector<std::pair<std::int64_t, std::string>> ids;
        {
          auto s = c.prepare("SELECT id, status FROM runs WHERE status IN ('queued', 'running') ORDER BY id");
          while (s.step()) ids.emplace_back(s.int64(0), s.text(1));
        }
        static const std::string sql = std::string("UPDATE runs SET status = 'interrupted', error = ?2, finished_at = ") +
                                       kNow + " WHERE id = ?1";
        for (const auto& [id, was] : ids) {
          const std::string why = reason + " (the run was " + was + ")";
          c.prepare(sql).bind(1, id).bind(2, why).exec();
          insert_event(c, id, std::nullopt, "status", status_payload("interrupted", why));
        }
        tx.commit();
        return static_cast<int>(ids.size());
      },
      Need::kFinal);
}

std::int64_t RunStore::create_run(const NewRun& run) {
  return write(
      [&](Connection& c) {
        Transaction tx(c);
        const std::int64_t id = insert_run(c, run);
        tx.commit();
        return id;
      },
      Need::kNewWork);
}

std::optional<RunRow> RunStore::update_run_meta(std::int64_t id, const std::optional<std::vector<std::string>>& tags,
                                                const std::optional<std::string>& note) {
  if (tags && tags->size() > kMaxTags) throw std::invalid_argument("at most " + std::to_string(kMaxTags) + " tags");
  if (tags)
    for (const auto& t : *tags)
      if (t.empty() || t.size() > kMaxTagLength) throw std::invalid_argument("a tag is 1 to 64 characters");
  if (note && note->size() > kMaxNoteLength) throw std::invalid_argument("a note is at most 4000 characters");
  const bool found = write([&](Connection& c) {
    Transaction tx(c);
    {
      auto s = c.prepare("SELECT 1 FROM runs WHERE id = ?1");
      s.bind(1, id);
      if (!s.step()) return false;
    }
    if (note) c.prepare("UPDATE runs SET note = ?2 WHERE id = ?1").bind(1, id).bind(2, *note).exec();
    if (tags) {
      c.prepare("DELETE FROM run_tags WHERE run_id = ?1").bind(1, id).exec();
      for (const auto& t : *tags)
        c.prepare("INSERT OR IGNORE INTO run_tags (run_id, tag) VALUES (?1, ?2)").bind(1, id).bind(2, t).exec();
    }
    tx.commit();
    return true;
  }, Need::kData);
  if (!found) return std::nullopt;
  return get_run(id);
}

bool RunStore::start_run(std::int64_t id) {
  try {
    return write(
        [&](Connection& c) {
          Transaction tx(c);
          static const std::string sql = std::string("UPDATE runs SET status = 'running', started_at = ") + kNow +
                                         " WHERE id = ?1 AND status = 'queued'";
          c.prepare(sql).bind(1, id).exec();
          if (c.changes() == 0) return false;
          insert_event(c, id, std::nullopt, "status", status_payload("running", std::nullopt));
          tx.commit();
          return true;
        },
        Need::kNewWork);
  } catch (const DiskFull& e) {
    // A run that cannot start is never left queued: it ends failed, saying why.
    finish_run(id, "failed", std::string(e.what()));
    throw;
  }
}

bool RunStore::finish_run(std::int64_t id, const std::string& status, const std::optional<std::string>& given) {
  // A final state is small and must get stored: it may use the reserve.
  return write(
      [&](Connection& c) {
        Transaction tx(c);
        const std::optional<std::string> error = with_stop_reason(c, id, status, given);
        static const std::string sql = std::string("UPDATE runs SET status = ?2, error = ?3, finished_at = ") + kNow +
                                       " WHERE id = ?1 AND status IN ('queued', 'running')";
        c.prepare(sql).bind(1, id).bind(2, status).bind(3, error).exec();
        if (c.changes() == 0) return false;
        insert_event(c, id, std::nullopt, "status", status_payload(status, error));
        tx.commit();
        return true;
      },
      Need::kFinal);
}

bool RunStore::save_result(std::int64_t id, const RunResult& r) {
  // Encoded before taking the writer (compression is the costly part; readers and other writes
  // need not wait for it).
  const bool raw = options_.trace_encoding == trace_codec::kLegacyEncoding;
  if (!raw && options_.trace_encoding != trace_codec::kEncoding)
    throw DbError(SQLITE_ERROR, "unknown trace encoding '" + options_.trace_encoding + "'");
  const std::vector<TraceRow> rows = trace_rows(r, options_.trace_encoding);
  const auto store = [&](Connection& c) {
    Transaction tx(c);
    if (!end_with_result(c, id, r)) return false;
    c.prepare("DELETE FROM traces WHERE run_id = ?1").bind(1, id).exec();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      auto s = c.prepare(
          "INSERT INTO traces (run_id, idx, channel, dt, samples, encoding, data, checksum) "
          "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)");
      s.bind(1, id)
          .bind(2, static_cast<std::int64_t>(i))
          .bind(3, rows[i].channel)
          .bind(4, r.dt)
          .bind(5, rows[i].samples)
          .bind(6, rows[i].encoding)
          .bind_blob(7, rows[i].data);
      if (rows[i].checksum) s.bind(8, *rows[i].checksum);
      else s.bind_null(8);
      s.exec();
    }
    insert_event(c, id, std::nullopt, "status", r.final_event_json);
    tx.commit();
    return true;
  };
  try {
    return write(store, Need::kData);
  } catch (const DiskFull& e) {
    // The result did not fit: the run still ends, failed, in the room the WAL or the reserve gives.
    std::size_t bytes = 0;
    for (const auto& row : rows) bytes += row.data.size();
    static const std::string prefix = "disk full: ";
    std::string why = e.what();
    if (why.rfind(prefix, 0) == 0) why.erase(0, prefix.size());
    finish_run(id, "failed",
               prefix + "the run's result (" + std::to_string((bytes + 1023) / 1024) + " KiB of traces) could not be stored: " + why);
    throw;
  }
}

std::optional<std::int64_t> RunStore::append_event(std::int64_t run_id, std::optional<double> t, const std::string& kind,
                                                   const std::string& payload_json) {
  return write([&](Connection& c) -> std::optional<std::int64_t> {
    if (kind == "param" || kind == "warning") {
      // Capped: a PATCH flood must not grow a run without bound; the excess is counted.
      auto s = c.prepare("SELECT count(*) FROM events WHERE run_id = ?1 AND kind IN ('param', 'warning')");
      s.bind(1, run_id);
      s.step();
      if (s.int64(0) >= options_.max_events) {
        c.prepare("UPDATE runs SET events_dropped = events_dropped + 1 WHERE id = ?1").bind(1, run_id).exec();
        return std::nullopt;
      }
    }
    insert_event(c, run_id, t, kind, payload_json);
    return c.last_insert_rowid();
  }, Need::kData);
}

RemoveResult RunStore::remove_run(std::int64_t id, bool force) {
  const RemoveResult result = write(
      [&](Connection& c) {
        Transaction tx(c);
        std::string status;
        {
          auto s = c.prepare("SELECT status FROM runs WHERE id = ?1");
          s.bind(1, id);
          if (!s.step()) return RemoveResult::kNotFound;
          status = s.text(0);
        }
        if (!force && !is_terminal_status(status)) return RemoveResult::kActive;
        c.prepare("DELETE FROM runs WHERE id = ?1").bind(1, id).exec();  // traces, events: ON DELETE CASCADE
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

std::optional<RunRow> RunStore::get_run(std::int64_t id) {
  auto c = reader();
  static const std::string sql = "SELECT " + kRunColumns + " FROM runs WHERE id = ?1";
  auto s = c->prepare(sql);
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return read_run(s);
}

namespace {
// The WHERE of list_runs: one fixed text whatever the filter (so it is prepared once): ?1-?5 the
// plain filters, then kMaxFilterTags tag slots and kMaxConditions condition slots, each unused
// when its first parameter is NULL. A condition is (source 0 metrics | 1 config, JSON path,
// operator index in kConditionOps, value); a run lacking the value does not match.
std::string list_where() {
  std::string w =
      " WHERE (?1 = '' OR controller = ?1) AND (?2 = '' OR status = ?2) AND (?3 = '' OR scenario = ?3)"
      " AND (?4 = '' OR instr(lower(name), lower(?4)) > 0) AND (?5 IS NULL OR suite_id = ?5)";
  int p = 8;
  for (std::size_t i = 0; i < kMaxFilterTags; ++i, ++p) {
    const std::string t = "?" + std::to_string(p);
    w += " AND (" + t + " IS NULL OR EXISTS (SELECT 1 FROM run_tags WHERE run_id = runs.id AND tag = " + t + "))";
  }
  for (std::size_t k = 0; k < kMaxConditions; ++k, p += 4) {
    const std::string src = "?" + std::to_string(p), path = "?" + std::to_string(p + 1),
                      op = "?" + std::to_string(p + 2), x = "?" + std::to_string(p + 3);
    const std::string v = "json_extract(CASE " + src + " WHEN 0 THEN metrics ELSE config END, " + path + ")";
    w += " AND (" + src + " IS NULL OR CASE " + op;
    for (std::size_t o = 0; o < kConditionOps.size(); ++o)
      w += " WHEN " + std::to_string(o) + " THEN " + v + " " + std::string(kConditionOps[o] == "=" ? "==" : kConditionOps[o]) + " " + x;
    w += " END)";
  }
  return w;
}
}  // namespace

RunPage RunStore::list_runs(const RunFilter& f) {
  std::string key = f.sort.empty() ? "-created_at" : f.sort;
  const bool desc = key[0] == '-';
  if (desc) key.erase(0, 1);
  if (!valid_sort_key(key)) key = "created_at";
  // One fixed text per sort order (whitelisted pieces only), so each is prepared once.
  std::string order;
  if (key == "created_at") order = desc ? "id DESC" : "id ASC";  // ids grow with created_at
  else if (key == "name") order = std::string("name COLLATE NOCASE ") + (desc ? "DESC" : "ASC") + ", id DESC";
  else  // unmeasured runs last: no metrics, or null figures (no sample in the window; older rows store 0 then)
    order = "(" + key + " IS NULL OR json_extract(metrics, '$." + key + "') IS NULL), " + key + (desc ? " DESC" : " ASC") +
            ", id DESC";
  if (f.tags.size() > kMaxFilterTags || f.where.size() > kMaxConditions)
    throw std::invalid_argument("list_runs: at most " + std::to_string(kMaxFilterTags) + " tags and " +
                                std::to_string(kMaxConditions) + " conditions");
  static const std::string where = list_where();
  const auto bind_filter = [&f](Statement& s) {
    s.bind(1, f.controller).bind(2, f.status).bind(3, f.scenario).bind(4, f.q).bind(5, f.suite_id);
    for (std::size_t i = 0; i < f.tags.size(); ++i) s.bind(static_cast<int>(8 + i), f.tags[i]);
    for (std::size_t k = 0; k < f.where.size(); ++k) {
      const RunCondition& w = f.where[k];
      const int b = static_cast<int>(8 + kMaxFilterTags + 4 * k);
      const auto op = std::find(kConditionOps.begin(), kConditionOps.end(), w.op);
      if (op == kConditionOps.end()) throw std::invalid_argument("list_runs: unknown operator '" + w.op + "'");
      s.bind(b, w.source == RunCondition::Source::kMetrics ? 0 : 1).bind(b + 1, w.path);
      s.bind(b + 2, static_cast<std::int64_t>(op - kConditionOps.begin()));
      if (w.number) s.bind(b + 3, *w.number);
      else s.bind(b + 3, w.text);
    }
  };
  RunPage page;
  auto c = reader();
  c->prepare("BEGIN").exec();  // one snapshot for the count and the page
  try {
    {
      auto s = c->prepare("SELECT count(*) FROM runs" + where);
      bind_filter(s);
      s.step();
      page.total = s.int64(0);
    }
    {
      auto s = c->prepare("SELECT " + kListColumns + " FROM runs" + where + " ORDER BY " + order +
                          " LIMIT ?6 OFFSET ?7");
      bind_filter(s);
      s.bind(6, f.limit).bind(7, f.offset);
      while (s.step()) page.runs.push_back(read_run(s));
    }
  } catch (...) {
    c->prepare("ROLLBACK").exec();
    throw;
  }
  c->prepare("COMMIT").exec();
  return page;
}

std::vector<EventRow> RunStore::events(std::int64_t run_id) {
  auto c = reader();
  auto s = c->prepare("SELECT id, run_id, t, kind, payload, created_at FROM events WHERE run_id = ?1 ORDER BY id");
  s.bind(1, run_id);
  std::vector<EventRow> out;
  while (s.step()) out.push_back({s.int64(0), s.int64(1), s.opt_real(2), s.text(3), s.text(4), s.text(5)});
  return out;
}

namespace {
// One snapshot: the run's event counts and one page of its events, read by `page_sql` (?1 the
// run, ?2 and ?3 its own bounds).
EventPage read_event_page(Connection& c, std::int64_t run_id, const char* page_sql, std::int64_t b2,
                          std::optional<std::int64_t> b3) {
  EventPage page;
  c.prepare("BEGIN").exec();
  try {
    {
      auto s = c.prepare("SELECT count(*), (SELECT events_dropped FROM runs WHERE id = ?1) FROM events WHERE run_id = ?1");
      s.bind(1, run_id);
      s.step();
      page.total = s.int64(0);
      page.dropped = s.opt_int64(1).value_or(0);
    }
    auto s = c.prepare(page_sql);
    s.bind(1, run_id).bind(2, b2);
    if (b3) s.bind(3, *b3);
    while (s.step()) page.events.push_back({s.int64(0), s.int64(1), s.opt_real(2), s.text(3), s.text(4), s.text(5)});
  } catch (...) {
    c.prepare("ROLLBACK").exec();
    throw;
  }
  c.prepare("COMMIT").exec();
  return page;
}
}  // namespace

EventPage RunStore::events_after(std::int64_t run_id, std::int64_t after, std::int64_t limit) {
  auto c = reader();
  return read_event_page(
      *c, run_id, "SELECT id, run_id, t, kind, payload, created_at FROM events WHERE run_id = ?1 AND id > ?2 ORDER BY id LIMIT ?3",
      after, limit);
}

EventPage RunStore::latest_events(std::int64_t run_id, std::int64_t limit) {
  auto c = reader();
  EventPage page = read_event_page(
      *c, run_id, "SELECT id, run_id, t, kind, payload, created_at FROM events WHERE run_id = ?1 ORDER BY id DESC LIMIT ?2",
      limit, std::nullopt);
  std::reverse(page.events.begin(), page.events.end());  // oldest first
  return page;
}

std::vector<ChannelInfo> RunStore::channels(std::int64_t run_id) {
  auto c = reader();
  auto s = c->prepare("SELECT channel, dt, samples FROM traces WHERE run_id = ?1 ORDER BY idx");
  s.bind(1, run_id);
  std::vector<ChannelInfo> out;
  while (s.step()) out.push_back({s.text(0), s.real(1), s.int64(2)});
  return out;
}

std::vector<ChannelData> RunStore::load_channels(std::int64_t run_id, const std::vector<std::string>& names,
                                                 std::int64_t begin, std::int64_t end) {
  std::vector<ChannelData> out;
  // Channels left to regeneration: read their digests here, re-simulate after the snapshot.
  struct Pending {
    std::size_t slot;
    std::int64_t samples, b, e;
    std::vector<std::byte> digests;
    std::uint64_t checksum;
  };
  std::vector<Pending> pending;
  std::optional<RunRow> run;
  {
    auto c = reader();
    c->prepare("BEGIN").exec();  // one snapshot across channels
    try {
      const auto corrupt = [&](const std::string& name, const std::string& why) {
        return CorruptTrace("trace of run " + std::to_string(run_id) + " channel " + name + " is corrupt (" + why +
                            "); it is not served");
      };
      struct Row {
        std::int64_t rowid = 0, samples = 0;
        std::string encoding;
        std::optional<std::int64_t> checksum;
      };
      const auto find = [&](const std::string& name) -> std::optional<Row> {
        auto s = c->prepare("SELECT id, samples, encoding, checksum FROM traces WHERE run_id = ?1 AND channel = ?2");
        s.bind(1, run_id).bind(2, name);
        if (!s.step()) return std::nullopt;
        return Row{s.int64(0), s.int64(1), s.text(2), s.opt_int64(3)};
      };
      // The whole data of a small row (a difference's operands, a regenerated channel's digests).
      const auto whole = [&](const Row& row) {
        auto s = c->prepare("SELECT data FROM traces WHERE id = ?1");
        s.bind(1, row.rowid);
        s.step();
        const auto d = s.blob(0);
        return std::vector<std::byte>(d.begin(), d.end());
      };
      // Samples [b, e) of a stored (encoded or raw) row: incremental blob I/O reads only the bytes
      // (blocks) of the window, not the whole channel.
      const auto read_stored = [&](const std::string& name, const Row& row, std::int64_t b, std::int64_t e,
                                   std::vector<double>& samples) {
        const bool blocks = trace_codec::is_block_encoding(row.encoding);
        if (!blocks && row.encoding != trace_codec::kLegacyEncoding)
          throw corrupt(name, "unknown encoding '" + row.encoding + "'");
        if (blocks && !row.checksum) throw corrupt(name, "no checksum");
        if (!(e > b || blocks)) return;
        sqlite3_blob* blob = nullptr;
        c->check(sqlite3_blob_open(c->handle(), "main", "traces", "data", row.rowid, 0, &blob), "open trace blob");
        struct Close {
          sqlite3_blob* b;
          ~Close() { sqlite3_blob_close(b); }
        } closer{blob};
        const std::size_t size = static_cast<std::size_t>(sqlite3_blob_bytes(blob));
        const auto read = [&](std::size_t offset, std::span<std::byte> bytes) {
          if (offset + bytes.size() > size) throw corrupt(name, "a block lies beyond the blob");
          c->check(sqlite3_blob_read(blob, bytes.data(), static_cast<int>(bytes.size()), static_cast<int>(offset)),
                   "read trace blob");
        };
        if (!blocks) {
          if (size != static_cast<std::size_t>(row.samples) * sizeof(double)) throw corrupt(name, "the blob has the wrong size");
          std::vector<std::byte> bytes(static_cast<std::size_t>(e - b) * sizeof(double));
          read(static_cast<std::size_t>(b) * sizeof(double), bytes);
          from_le_bytes(bytes.data(), static_cast<std::size_t>(e - b), samples);
          return;
        }
        try {
          trace_codec::decode(row.encoding, read, size, static_cast<std::uint64_t>(*row.checksum),
                              static_cast<std::size_t>(row.samples), static_cast<std::size_t>(b),
                              static_cast<std::size_t>(e), samples);
        } catch (const trace_codec::Corrupt& x) {
          throw corrupt(name, x.what());
        }
      };
      for (const auto& name : names) {
        const auto row = find(name);
        if (!row) continue;
        const std::int64_t b = std::clamp<std::int64_t>(begin, 0, row->samples);
        const std::int64_t e = std::clamp<std::int64_t>(end, b, row->samples);
        ChannelData ch{name, {}};
        if (row->encoding == kDifferenceEncoding) {
          const auto [lhs, rhs] = difference_operands(whole(*row));
          const auto l = find(lhs), r = find(rhs);
          const auto stored = [](const std::optional<Row>& o) {
            return o && o->encoding != kDifferenceEncoding && o->encoding != kRegenerateEncoding;
          };
          if (!stored(l) || !stored(r) || l->samples != row->samples || r->samples != row->samples)
            throw corrupt(name, "the difference names channels that are not stored");
          std::vector<double> a, d;
          read_stored(lhs, *l, b, e, a);
          read_stored(rhs, *r, b, e, d);
          ch.samples.resize(a.size());
          for (std::size_t i = 0; i < a.size(); ++i) ch.samples[i] = a[i] - d[i];
        } else if (row->encoding == kRegenerateEncoding) {
          if (!row->checksum) throw corrupt(name, "no checksum");
          pending.push_back({out.size(), row->samples, b, e, whole(*row), static_cast<std::uint64_t>(*row->checksum)});
        } else {
          read_stored(name, *row, b, e, ch.samples);
        }
        out.push_back(std::move(ch));
      }
      if (!pending.empty()) {
        static const std::string sql = "SELECT " + kRunColumns + " FROM runs WHERE id = ?1";
        auto s = c->prepare(sql);
        s.bind(1, run_id);
        if (s.step()) run = read_run(s);
      }
    } catch (...) {
      c->prepare("ROLLBACK").exec();
      throw;
    }
    c->prepare("COMMIT").exec();
  }
  if (pending.empty()) return out;

  // Re-simulated outside the snapshot (it may take a while); served only where every block read
  // matches the digests stored with the run.
  std::vector<std::string> wanted;
  std::int64_t upto = 0;
  // Up to the end of the last block the reads touch: each block is checked whole against its digest.
  constexpr auto kBlock = static_cast<std::int64_t>(trace_codec::kBlockSamples);
  for (const auto& p : pending) {
    if (p.e > p.b) {
      wanted.push_back(out[p.slot].name);
      upto = std::max(upto, std::min<std::int64_t>(p.samples, (p.e + kBlock - 1) / kBlock * kBlock));
    }
  }
  if (wanted.empty()) return out;
  std::string list;
  for (const auto& w : wanted) list += (list.empty() ? "" : ", ") + w;
  const std::string what = "run " + std::to_string(run_id) + " did not store " + list;
  Regenerator regenerate;
  {
    std::lock_guard lock(regenerate_mutex_);
    regenerate = options_.regenerate;
  }
  if (!run) throw TraceNotRegenerable(what + " and is gone");
  if (!regenerate) throw TraceNotRegenerable(what + " (they are regenerated on demand) and this store cannot re-simulate runs");
  const auto values = regenerate(*run, wanted, upto);
  std::string failed;
  for (const auto& p : pending) {
    if (p.e <= p.b) continue;
    const auto k = static_cast<std::size_t>(std::find(wanted.begin(), wanted.end(), out[p.slot].name) - wanted.begin());
    if (k >= values.size() || !regenerated_matches(p.digests, p.checksum, p.samples, values[k], p.b, p.e))
      failed += (failed.empty() ? "" : ", ") + out[p.slot].name;
  }
  if (!failed.empty())
    throw TraceNotRegenerable("run " + std::to_string(run_id) + " did not store " + failed +
                              " (they are regenerated on demand), and re-simulating it now does not give back what it "
                              "recorded: pealab " + run->version + " ran it and the simulation has changed since, so "
                              "these channels are lost; the channels it stored are intact");
  for (const auto& p : pending) {
    if (p.e <= p.b) continue;
    const auto k = static_cast<std::size_t>(std::find(wanted.begin(), wanted.end(), out[p.slot].name) - wanted.begin());
    out[p.slot].samples.assign(values[k].begin() + p.b, values[k].begin() + p.e);
  }
  return out;
}

void RunStore::set_regenerator(Regenerator regenerate) {
  std::lock_guard lock(regenerate_mutex_);
  options_.regenerate = std::move(regenerate);
}

std::pair<std::int64_t, std::vector<std::int64_t>> RunStore::create_suite(const std::string& kind,
                                                                          const std::string& gains,
                                                                          const std::string& jobs_json,
                                                                          const std::vector<NewRun>& runs) {
  return write([&](Connection& c) {
    Transaction tx(c);
    static const std::string sql =
        std::string("INSERT INTO suites (kind, gains, created_at, jobs) VALUES (?1, ?2, ") + kNow + ", ?3)";
    c.prepare(sql).bind(1, kind).bind(2, gains).bind(3, jobs_json).exec();
    const std::int64_t suite = c.last_insert_rowid();
    std::vector<std::int64_t> ids;
    for (NewRun r : runs) {
      r.suite_id = suite;
      ids.push_back(insert_run(c, r));
    }
    // A suite run's gain set is its job's "gains" (paper, tuned, ...: the built-in preset of
    // that name), so the Runs list tells a paper-gains run from a tuned one.
    for (std::size_t i = 0; i < ids.size(); ++i)
      c.prepare("UPDATE runs SET preset = coalesce(preset, json_extract(?1, '$[' || ?2 || '].gains')) WHERE id = ?3")
          .bind(1, jobs_json)
          .bind(2, static_cast<std::int64_t>(i))
          .bind(3, ids[i])
          .exec();
    tx.commit();
    return std::pair<std::int64_t, std::vector<std::int64_t>>{suite, ids};
  }, Need::kNewWork);
}

std::optional<SuiteRow> RunStore::get_suite(std::int64_t id) {
  auto c = reader();
  auto s = c->prepare("SELECT id, kind, gains, created_at, jobs, result FROM suites WHERE id = ?1");
  s.bind(1, id);
  if (!s.step()) return std::nullopt;
  return SuiteRow{s.int64(0), s.text(1), s.text(2), s.text(3), s.text(4), s.opt_text(5)};
}

void RunStore::set_suite_result(std::int64_t id, const std::string& result_json) {
  write([&](Connection& c) {
    c.prepare("UPDATE suites SET result = ?2 WHERE id = ?1").bind(1, id).bind(2, result_json).exec();
  }, Need::kData);
}

}  // namespace pealab::db

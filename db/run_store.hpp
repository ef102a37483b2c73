#pragma once
// RunStore: every run pealab has queued, with its config, status history, metrics, traces and
// events, in one SQLite file (WAL mode). Migrations from db/migrations run at open. Every
// statement is prepared once per connection and reused; every multi-row write is one
// transaction. Thread-safe: one writer connection behind a mutex, and a small pool of reader
// connections so GETs never wait behind a large write (WAL readers see the last commit).
//
// The store knows nothing of JSON: configs, metrics and event payloads are JSON text handed in
// by the server's edge, stored and handed back as they are.
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <memory>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pealab::db {

class Connection;
class IntegrityWatch;

/// A write refused because the store is not writable (read-only file, database replaced or
/// deleted while serving, disk full at start): the API answers 503 with `what()`.
class Unavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A write refused or lost because the disk is full, or too full to hold the reserve (see
/// RunStore::Options::reserve_bytes): the API answers 507 with `what()`, which starts with
/// "disk full". Deletes and the final states of runs are still stored.
class DiskFull : public Unavailable {
 public:
  using Unavailable::Unavailable;
};

/// A stored trace blob that does not match its checksum or does not decode (never served).
class CorruptTrace : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A channel that was not stored (the record set left it to be regenerated) and cannot be
/// regenerated now: the API answers 409 with `what()` (which channels, why, what is stored).
class TraceNotRegenerable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// The last periodic PRAGMA quick_check of a serving store (RunStore::Options::integrity_check_s).
struct IntegrityReport {
  std::optional<std::string> checked_at;  ///< ISO 8601 UTC of the last finished check (none yet: nullopt)
  bool ok = true;                         ///< false once a check found damage
  std::string report;                     ///< quick_check's first findings when not ok, or why it could not run
  double took_s = 0.0;                    ///< wall time of the last check
  double every_s = 0.0;                   ///< the interval now (0: no periodic check)
};

/// What /api/health reports about the store and its disk.
struct StoreHealth {
  std::string status = "ok";  ///< ok | read_only | degraded
  std::string reason;         ///< why, when not ok
  std::optional<std::uint64_t> free_bytes;  ///< on the database's file system
  std::uint64_t db_bytes = 0, wal_bytes = 0, reserve_bytes = 0;
  std::uint64_t min_free_bytes = 0;  ///< below this much free space no new work is taken (the reserve's size)
  bool accepts_work = true;          ///< new runs, suites, studies and presets are stored
  IntegrityReport integrity;
};

/// What `create_run` stores for a new, queued run.
struct NewRun {
  std::string name;
  std::string scenario;
  std::string pace = "fast";  ///< "fast" | "realtime"
  std::string controller;
  std::string backend = "sim";
  std::string config_json;    ///< canonical experiment JSON
  double dt = 2e-4;           ///< s
  std::int64_t total_steps = 0;
  std::optional<std::int64_t> suite_id;
  std::optional<std::string> stage;  ///< the admin-configured stage a hardware run drives
  std::optional<std::string> plugin_file;    ///< controller plugin the run uses (nullopt: built in)
  std::optional<std::string> plugin_sha256;  ///< hex SHA-256 of plugin_file
  std::optional<std::int64_t> study_id, study_index;  ///< the study whose point this run is
  std::optional<std::string> study_point;             ///< JSON {PATH: VALUE} of that point
  /// The gain preset the params came from (controller.preset); the run's tune_job is then the
  /// tuning job that wrote that preset, read from presets.tune_job as the row is stored.
  std::optional<std::string> preset;
  /// Payloads (JSON text) of warning events about the config, stored in the transaction that
  /// creates the run, right after its "queued" status: a fast run cannot end before them.
  std::vector<std::string> warnings;
};

/// One stored run (a row of `runs`).
struct RunRow {
  std::int64_t id = 0;
  std::string name, scenario, status, pace, controller, backend, config_json, created_at, version;
  std::optional<std::string> started_at, finished_at, metrics_json, error;
  std::optional<std::string> finals_json;  ///< named scalars computed at the end (suites)
  std::optional<std::string> stage;        ///< the stage a hardware run drove
  std::optional<std::string> timing_json;  ///< real-time figures of a stage run (JSON object)
  double dt = 0.0;
  std::int64_t total_steps = 0, steps_done = 0;
  std::optional<std::int64_t> suite_id;
  std::int64_t events_dropped = 0;  ///< events beyond the per-run cap, not stored
  std::optional<std::string> plugin_file, plugin_sha256;  ///< controller plugin (nullopt: built in)
  std::optional<std::string> preset;      ///< gain preset the params came from
  std::optional<std::int64_t> tune_job;   ///< tuning job that wrote that preset
  std::string note;                       ///< the user's note ("" when none)
  std::vector<std::string> tags;          ///< the user's tags, alphabetical
};

/// Limits of a run's tags and note (PATCH /api/runs/{id} checks them and names the field).
inline constexpr std::size_t kMaxTags = 32, kMaxTagLength = 64, kMaxNoteLength = 4000;

/// One condition of `list_runs` on a stored JSON value: json_extract(<source>, path) <op> value.
struct RunCondition {
  enum class Source { kMetrics, kConfig };
  Source source = Source::kMetrics;
  std::string path;   ///< JSON path, "$.e_rms" or "$.controller.params.kp"
  std::string op;     ///< one of kConditionOps
  std::optional<double> number;  ///< compared as a number when set, else as `text`
  std::string text;
};
/// The operators a RunCondition may use, in the order the store numbers them.
inline constexpr std::array<std::string_view, 6> kConditionOps{"<", "<=", ">", ">=", "=", "!="};
/// At most this many conditions and tags in one RunFilter (one fixed SQL text serves them all).
inline constexpr std::size_t kMaxConditions = 8, kMaxFilterTags = 4;

/// One stored event (a row of `events`).
struct EventRow {
  std::int64_t id = 0;
  std::int64_t run_id = 0;
  std::optional<double> t;  ///< run time (s), when it took effect in the loop
  std::string kind;         ///< param | stop | warning | status | estop
  std::string payload_json;
  std::string created_at;
};

/// Name, sample period and length of one stored channel.
struct ChannelInfo {
  std::string name;
  double dt = 0.0;
  std::int64_t samples = 0;
};

/// Samples of one channel (a window of it when asked).
struct ChannelData {
  std::string name;
  std::vector<double> samples;
};

/// How one channel of a RunResult is stored. Every hint is verified on the samples when the
/// result is stored; a channel that does not match its plan is stored encoded.
struct ChannelPlan {
  enum class Kind {
    kStore,       ///< encoded (trace_codec), with the hints below
    kDifference,  ///< minuend - subtrahend, sample by sample (e = x - xd): nothing stored
    kRegenerate,  ///< not stored: a digest per block, re-simulated on demand (Options::regenerate)
  };
  Kind kind = Kind::kStore;
  /// kStore: the converter grid the samples lie on (lo + code * step), e.g. the ADC of x.
  std::optional<std::pair<double, double>> grid;  ///< {lo, step}
  /// kStore: the sample period when the channel is t_k = k dt.
  std::optional<double> ramp_step;
  std::string minuend, subtrahend;  ///< kDifference: channel names of the result
};

/// The end of a run that got to run: stored in one transaction with its traces.
struct RunResult {
  std::string status;               ///< completed | diverged | stopped | failed | faulted
  std::optional<std::string> error;
  std::string metrics_json;
  std::optional<std::string> finals_json;  ///< JSON object of named scalars, if any
  std::optional<std::string> timing_json;  ///< JSON real-time figures (stage runs)
  double e_rl = 0.0, e_rms = 0.0, e_max = 0.0;  ///< copies for sorting (non-finite -> NULL)
  std::int64_t steps_done = 0;
  double dt = 0.0;
  std::vector<std::string> channel_names;
  std::vector<std::span<const double>> channels;  ///< same length each
  /// One per channel (empty: every channel kStore without hints).
  std::vector<ChannelPlan> plans;
  std::string final_event_json = "{}";            ///< payload of the closing `status` event
};

/// Re-simulates a stored run for channels it did not store: returns, for each name, the samples
/// [0, n) with n >= `end` (or the run's length). Throws TraceNotRegenerable saying why it cannot.
using Regenerator =
    std::function<std::vector<std::vector<double>>(const RunRow& run, const std::vector<std::string>& names,
                                                   std::int64_t end)>;

/// Filter, order and page of `list_runs`. Empty strings match everything.
struct RunFilter {
  std::string controller, status, scenario;
  std::string q;  ///< case-insensitive substring of the name
  std::optional<std::int64_t> suite_id;
  std::vector<std::string> tags;        ///< runs carrying every one of these (at most kMaxFilterTags)
  std::vector<RunCondition> where;      ///< all must hold (at most kMaxConditions)
  /// created_at | name | e_rms | e_rl | e_max, '-' prefix for descending.
  std::string sort = "-created_at";
  std::int64_t limit = 50;
  std::int64_t offset = 0;
};

/// A page of a run's events, oldest first.
struct EventPage {
  std::int64_t total = 0;    ///< stored events of the run
  std::int64_t dropped = 0;  ///< events not stored (beyond the cap)
  std::vector<EventRow> events;
};

struct RunPage {
  std::int64_t total = 0;  ///< matching runs, ignoring limit/offset
  std::vector<RunRow> runs;
};

/// A stored suite (a row of `suites`).
struct SuiteRow {
  std::int64_t id = 0;
  std::string kind, gains, created_at, jobs_json;
  std::optional<std::string> result_json;
};

enum class RemoveResult { kRemoved, kNotFound, kActive };

/// A finished study stored whole, with its points (`pealab study merge`).
struct NewStudy {
  std::string name, kind, spec_json, digest, source = "merge", status = "completed";
  std::int64_t points = 0;
  std::optional<std::string> error;           ///< first reasons of failed points
  std::optional<std::string> results_digest;  ///< over the merged files' content digests
};
/// One point of it: its run (study_index and study_point set) and how it ended (metrics only).
struct StudyPointRow {
  NewRun run;
  RunResult result;
};
/// What import_study did: stored the study, or found it merged before (the same spec digest)
/// with the same results, or with other ones (nothing stored either way).
enum class ImportOutcome { kStored, kAlreadyStored, kConflict };
struct ImportResult {
  std::int64_t id = 0;  ///< the study stored, or the one found
  ImportOutcome outcome = ImportOutcome::kStored;
};

/// A named controller preset (a row of `presets`).
struct PresetRow {
  std::string name, controller, params_json, created_at;
  std::optional<std::int64_t> tune_job;  ///< the tuning job that wrote it
};

/// A suite with its run counts, for listings.
struct SuiteListRow {
  std::int64_t id = 0;
  std::string kind, gains, created_at;
  std::int64_t runs = 0, active = 0;  ///< runs stored, and of them queued or running
};

/// The sort keys `list_runs` accepts (without the '-' prefix).
bool valid_sort_key(const std::string& key);
/// Every status a run can have (the runs.status CHECK of db/schema.sql), queued and running first;
/// the others are the statuses a run ends in. Served by GET /api/schema to every layer.
inline constexpr std::array<std::string_view, 8> kRunStatuses{
    "queued", "running", "completed", "diverged", "stopped", "failed", "interrupted", "faulted"};
/// True for the statuses a run ends in (all of kRunStatuses but queued and running).
bool is_terminal_status(const std::string& status);

class RunStore {
 public:
  struct Options {
    int readers = 3;              ///< reader connections for concurrent GETs
    std::string version = "0.0.0";  ///< stored with each new run
    /// Encoding of new trace blobs: trace_codec::kEncoding, or "f64le" (raw, every channel
    /// stored whatever its plan; benchmarks and tests of older databases).
    std::string trace_encoding = "zstd-forms-4k";
    /// Re-simulates runs for the channels they did not store (ChannelPlan::kRegenerate); without
    /// one (and without set_regenerator), reading such a channel throws TraceNotRegenerable.
    Regenerator regenerate = {};
    /// param and warning events stored per run; beyond, they are counted in events_dropped
    /// (status and stop events are always stored).
    std::int64_t max_events = 1000;
    /// Bytes of `<db>.reserve`, a file given back when the disk is full so that deletes and
    /// final states can still be written, then re-created (0: none). It is also the low-water
    /// mark: while the reserve is not held, or less than this is free besides it, the store takes
    /// no new work (DiskFull, health `degraded` "disk full: ...") but still stores final states and
    /// deletes; it takes work again once a delete (or anything else) gives the room back.
    std::uint64_t reserve_bytes = 8u << 20;
    /// Seconds between two PRAGMA quick_check runs of the open database on a background thread
    /// (0: none; `pealab serve` sets 600). A check that takes longer than 1 % of the interval
    /// stretches it to 100 times its duration, so checking costs at most 1 % of one core.
    double integrity_check_s = 0.0;
    /// PRAGMA journal_size_limit: the WAL is truncated to this after a checkpoint.
    std::int64_t journal_size_limit = 64 << 20;
    /// PRAGMA wal_autocheckpoint (pages): the WAL is checkpointed when it grows past this.
    int wal_autocheckpoint = 4000;
  };

  /// Opens or creates the database, checks it (PRAGMA quick_check: throws DbError when it is
  /// damaged), applies pending migrations (each in its own transaction) and enables incremental
  /// auto-vacuum (a one-time VACUUM on older databases). Throws DbError (e.g. a database newer
  /// than this binary). A file that cannot be written (read-only file or file system, or a disk
  /// too full to start) opens read-only: health() says why and writes throw Unavailable.
  explicit RunStore(const std::string& path, Options options);
  explicit RunStore(const std::string& path) : RunStore(path, Options{}) {}
  ~RunStore();
  RunStore(const RunStore&) = delete;
  /// The database file (other stores open their own connection on it).
  const std::string& path() const noexcept { return path_; }
  RunStore& operator=(const RunStore&) = delete;

  /// ok, read_only or degraded (the database file was deleted or replaced while open, a periodic
  /// quick_check found damage, or the disk is full: below the reserve), with disk figures.
  /// Checks the file's identity and the free space.
  StoreHealth health();
  /// Throws DiskFull when no new work may be stored now (the reserve cannot be held, or less than
  /// its size is free besides it), Unavailable when nothing may be written. Stores whose rows
  /// live in other tables (studies, tuning jobs) ask before they create anything.
  void require_room();
  /// True while writes are accepted.
  bool writable();
  /// What VACUUM/migration work the start did, for the log (empty when none).
  const std::string& startup_note() const noexcept { return startup_note_; }

  /// PRAGMA user_version of the open database, and the version this binary migrates to.
  int schema_version();
  static int latest_schema_version() noexcept;

  /// Startup recovery: every queued or running run becomes `interrupted` with `reason` (and a
  /// status event). Returns how many.
  int mark_interrupted(const std::string& reason);

  /// Stores a queued run (and its `status` event); returns its id.
  std::int64_t create_run(const NewRun& run);
  /// queued -> running (started_at now). False if the run was not queued.
  bool start_run(std::int64_t id);
  /// Ends a run without a result (queued -> stopped, or failed before or while running).
  /// False if the run had already ended.
  bool finish_run(std::int64_t id, const std::string& status, const std::optional<std::string>& error);
  /// Ends a run with its metrics and traces, in one transaction. False if it had already ended.
  /// When the result does not fit on the disk the run ends `failed` ("disk full: ...", stored in
  /// the room the WAL checkpoint or the reserve gives) and DiskFull is thrown.
  bool save_result(std::int64_t id, const RunResult& result);
  /// Stores a run that ended without a trace (a study's metrics-only point, or a point that
  /// failed before it ran: empty metrics_json) in one transaction; returns its id. New work:
  /// refused (DiskFull) on a disk short of room.
  std::int64_t store_finished_run(const NewRun& run, const RunResult& result);
  /// Appends an event; returns its id, or nullopt when the run has max_events param/warning
  /// events already (then it counts in the run's events_dropped).
  std::optional<std::int64_t> append_event(std::int64_t run_id, std::optional<double> t, const std::string& kind,
                                           const std::string& payload_json);
  /// Deletes a run with its traces and events; refused while queued or running unless `force`
  /// (a run no worker holds, whose final state could not be stored). Frees its pages
  /// (incremental vacuum) and bounds the WAL. Uses the reserve when the disk is full.
  RemoveResult remove_run(std::int64_t id, bool force = false);

  std::optional<RunRow> get_run(std::int64_t id);
  RunPage list_runs(const RunFilter& filter);
  std::vector<EventRow> events(std::int64_t run_id);
  /// Events with id > after, oldest first, at most `limit`.
  EventPage events_after(std::int64_t run_id, std::int64_t after, std::int64_t limit);
  /// The latest `limit` events, oldest first.
  EventPage latest_events(std::int64_t run_id, std::int64_t limit);
  /// Stored channels of a run, in recorded order (empty until the run ended with a result).
  std::vector<ChannelInfo> channels(std::int64_t run_id);
  /// Samples [begin, end) of the named channels (clamped to what is stored), read in one
  /// snapshot. Unknown names are skipped. Reads only the blocks asked for; throws CorruptTrace
  /// when a blob does not match its checksum. Channels left to regeneration are re-simulated
  /// (Options::regenerate) up to `end` and checked against their stored digests; throws
  /// TraceNotRegenerable when that is not possible or they do not match.
  std::vector<ChannelData> load_channels(std::int64_t run_id, const std::vector<std::string>& names,
                                         std::int64_t begin = 0, std::int64_t end = INT64_MAX);

  /// Sets the re-simulation of channels left to regeneration (Options::regenerate). Thread-safe.
  void set_regenerator(Regenerator regenerate);

  /// Stores a suite and its queued runs in one transaction; returns the suite id and run ids.
  std::pair<std::int64_t, std::vector<std::int64_t>> create_suite(const std::string& kind, const std::string& gains,
                                                                   const std::string& jobs_json,
                                                                   const std::vector<NewRun>& runs);
  std::optional<SuiteRow> get_suite(std::int64_t id);
  /// Caches the evaluated result of a suite.
  void set_suite_result(std::int64_t id, const std::string& result_json);

  // ---- workflow (run_store_workflow.cpp) ----
  /// Every suite, newest first, with run counts.
  std::vector<SuiteListRow> list_suites();
  /// Deletes a suite and all its runs (traces, events) in one transaction; refused (kActive)
  /// while any of its runs is queued or running. Gives the space back like remove_run.
  RemoveResult remove_suite(std::int64_t id);
  /// Deletes a study (the `studies` row) and all its runs in one transaction; refused (kActive)
  /// while any of its runs is queued or running (the caller stops a running study first). Gives
  /// the space back like remove_run.
  RemoveResult remove_study(std::int64_t id);
  /// Ends a running study (completed | completed_with_failures | stopped | failed | interrupted)
  /// with the first reasons of its failed points. A final state: stored on a full disk too.
  void end_study(std::int64_t id, const std::string& status, const std::optional<std::string>& error);
  /// Stores a finished study and every point's run in one transaction: all or nothing. A spec
  /// merged before (same digest, source "merge") is not stored again. New work (DiskFull).
  ImportResult import_study(const NewStudy& study, const std::vector<StudyPointRow>& points);
  /// Stores or replaces a named preset; `tune_job` names the tuning job whose result it is
  /// (nullopt: saved by a user).
  void save_preset(const std::string& name, const std::string& controller, const std::string& params_json,
                   std::optional<std::int64_t> tune_job = std::nullopt);
  /// Sets a run's tags (replacing them; deduplicated) and/or its note, at any status. Returns the
  /// updated run, or nullopt when there is no such run. Throws std::invalid_argument beyond the
  /// limits above (the edge checks them first, naming the field).
  std::optional<RunRow> update_run_meta(std::int64_t id, const std::optional<std::vector<std::string>>& tags,
                                        const std::optional<std::string>& note);
  std::optional<PresetRow> get_preset(const std::string& name);
  /// Every preset, by name.
  std::vector<PresetRow> list_presets();
  /// False when there was no such preset.
  bool remove_preset(const std::string& name);

 private:
  class Lease;
  Lease reader();
  /// What a write is, for a disk that is full (run_store_space.cpp):
  ///   kNewWork  new rows (runs, suites, presets): refused while short of room;
  ///   kData     results, events, caches: tried; on a full disk nothing is stored (DiskFull);
  ///   kFinal    final states and deletes: on a full disk the WAL is checkpointed and truncated,
  ///             then the reserve is given back, and the write is tried again each time.
  enum class Need { kNewWork, kData, kFinal };
  /// Runs `f` on the writer connection under the writer mutex, after checking the database file
  /// is still ours (else Unavailable) and, for kNewWork, that there is room (else DiskFull).
  template <class F>
  auto write(F&& f, Need need);
  /// Under state_mutex_: the path still names the file we opened; else degrade.
  void check_file_locked();
  void degrade_locked(std::string status, std::string reason);
  /// Under state_mutex_: why no new work fits now (empty: it does). Re-creates a missing reserve
  /// when there is room for it and the low-water mark besides.
  std::string space_problem_locked();
  /// Under the writer mutex, after SQLITE_FULL: step 0 checkpoints and truncates the WAL, step 1
  /// gives the reserve back too. False when the step had nothing to give.
  bool make_room_locked(int step);
  /// Under the writer mutex after a write: near the low-water mark the WAL is checkpointed and
  /// truncated at once, so it never eats the room the reserve keeps.
  void bound_wal_locked();
  /// Under the writer mutex after a delete: free pages back to the file system (incremental
  /// vacuum in steps, each followed by a truncating checkpoint), then the reserve again.
  void give_back_space_locked();
  static int schema_version_of(Connection& c);
  void open();
  void prepare_writer(int have);
  void open_writable();
  void check_integrity(Connection& c);
  void open_readers(int mode);
  void open_read_only(const std::string& reason);
  std::int64_t insert_run(Connection& c, const NewRun& run);
  /// The end of a queued or running run with its metrics (traces are the caller's), in the
  /// caller's transaction. False if the run had already ended. Empty metrics_json: NULL.
  static bool end_with_result(Connection& c, std::int64_t id, const RunResult& r);
  void insert_event(Connection& c, std::int64_t run_id, std::optional<double> t, const std::string& kind,
                    const std::string& payload_json);

  Options options_;
  std::string path_, reserve_path_;
  std::uint64_t dev_ = 0, ino_ = 0;  // identity of the database file when opened
  std::mutex state_mutex_;               // guards status_, reason_, full_ (never held while writing)
  std::string status_ = "ok", reason_;
  std::string full_;                     // why the disk is too full for new work ("" while it is not)
  std::atomic<bool> writable_{true};
  std::string startup_note_;
  std::mutex writer_mutex_;
  std::unique_ptr<Connection> writer_;
  struct Reader;
  std::vector<std::unique_ptr<Reader>> readers_;
  std::atomic<unsigned> next_reader_{0};
  std::mutex regenerate_mutex_;  // guards options_.regenerate (set_regenerator)
  std::unique_ptr<IntegrityWatch> integrity_;  // the periodic quick_check (integrity_check_s > 0)
};

}  // namespace pealab::db

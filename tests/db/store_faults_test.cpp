// The store under faults: a disk too full for its reserve takes no new work but still stores
// final states and deletes; a run that cannot start or whose result does not fit ends `failed`
// ("disk full") instead of staying queued or running; deleting a suite or a study gives its space
// back to the file system; a merged study is stored all or nothing, once per spec; damage that
// appears while the store is open is found by the periodic quick_check. The disk tests mount a
// small tmpfs and so need root (CI runs as root); they say so and skip otherwise.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <random>
#include <thread>

#include "db/db_files.hpp"
#include "db/integrity_watch.hpp"
#include "db/run_store.hpp"
#include "db/sqlite.hpp"
#include "temp_db.hpp"

using namespace pealab::db;
namespace fs = std::filesystem;

namespace {

constexpr std::uint64_t kMiB = 1 << 20;

// A tmpfs of `size` mounted for one test.
class SmallDisk {
 public:
  explicit SmallDisk(const std::string& size) {
    dir_ = fs::temp_directory_path() / ("pealab-disk-" + std::to_string(::getpid()) + "-" + std::to_string(counter_++));
    fs::create_directories(dir_);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) == 0;
  }
  ~SmallDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
    std::error_code ec;
    fs::remove_all(dir_, ec);
  }
  bool mounted() const { return mounted_; }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 private:
  static inline int counter_ = 0;
  fs::path dir_;
  bool mounted_ = false;
};

#define NEED_SMALL_DISK(disk)                                                                               \
  if (!(disk).mounted())                                                                                    \
  GTEST_SKIP() << "needs root to mount a small tmpfs (a disk that really fills); CI runs as root, this is uid " \
               << ::getuid()

// Writes until the file system is full, leaving about `leave` bytes free.
void fill(const std::string& path, std::uint64_t leave) {
  const auto free = free_bytes(fs::path(path).parent_path().string()).value_or(0);
  if (free > leave) {
    ASSERT_TRUE(allocate_file(path, free - leave)) << "could not fill " << path;
  }
}

NewRun new_run(const std::string& name) {
  NewRun nr;
  nr.name = name;
  nr.controller = "open_loop";
  nr.config_json = "{}";
  return nr;
}

// A result whose traces do not compress (random bits): about 8 bytes a sample and channel.
struct BigResult {
  std::vector<std::vector<double>> cols;
  RunResult result;
  explicit BigResult(std::size_t samples, int channels = 4) {
    std::mt19937_64 rng(11);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (int c = 0; c < channels; ++c) {
      cols.emplace_back(samples);
      for (auto& v : cols.back()) v = u(rng);
      result.channel_names.push_back("c" + std::to_string(c));
    }
    for (const auto& c : cols) result.channels.emplace_back(c);
    result.status = "completed";
    result.metrics_json = "{}";
    result.steps_done = static_cast<std::int64_t>(samples);
    result.dt = 2e-4;
  }
};

std::int64_t stored_big_run(RunStore& store, std::size_t samples, std::optional<std::int64_t> suite = std::nullopt) {
  NewRun nr = new_run("big");
  nr.suite_id = suite;
  const auto id = store.create_run(nr);
  EXPECT_TRUE(store.start_run(id));
  BigResult big(samples);
  EXPECT_TRUE(store.save_result(id, big.result));
  return id;
}

std::int64_t scalar(const std::string& path, const std::string& sql) {
  Connection c(path, Connection::Mode::kReadOnly);
  auto s = c.prepare(sql);
  return s.step() ? s.int64(0) : -1;
}

}  // namespace

TEST(StoreSpace, ADiskThatCannotHoldTheReserveTakesNoNewWorkButFinalStatesAndDeletes) {
  SmallDisk disk("24m");
  NEED_SMALL_DISK(disk);
  const std::string path = disk.path("lab.db");
  std::int64_t queued = 0, done = 0;
  {
    RunStore store(path);
    EXPECT_EQ(store.health().status, "ok");
    queued = store.create_run(new_run("queued before"));
    done = stored_big_run(store, 20000);
  }
  fill(disk.path("other"), 6 * kMiB);  // another program took the room: less than the reserve
  RunStore store(path);
  EXPECT_EQ(store.health().reserve_bytes, 8 * kMiB) << "the reserve file of the first start is still there";
  const StoreHealth h = store.health();
  EXPECT_EQ(h.status, "degraded");
  EXPECT_EQ(h.reason.rfind("disk full", 0), 0u) << h.reason;
  EXPECT_FALSE(h.accepts_work);
  EXPECT_EQ(h.min_free_bytes, 8 * kMiB);
  try {
    store.create_run(new_run("new"));
    FAIL() << "new work was taken below the low-water mark";
  } catch (const DiskFull& e) {
    EXPECT_EQ(std::string(e.what()).rfind("disk full", 0), 0u) << e.what();
  }
  EXPECT_THROW(store.save_preset("p", "pid_dob", "{}"), DiskFull);
  EXPECT_THROW(store.require_room(), DiskFull);
  // A queued run that cannot start ends failed with the reason; it is never left queued.
  EXPECT_THROW(store.start_run(queued), DiskFull);
  const auto row = store.get_run(queued);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->status, "failed");
  ASSERT_TRUE(row->error);
  EXPECT_EQ(row->error->rfind("disk full", 0), 0u) << *row->error;
  // Deletes work, and once the other program's file is gone the store takes work again.
  EXPECT_EQ(store.remove_run(done), RemoveResult::kRemoved);
  remove_file(disk.path("other"));
  EXPECT_EQ(store.health().status, "ok");
  EXPECT_NO_THROW(store.create_run(new_run("after")));
}

TEST(StoreSpace, AResultThatDoesNotFitEndsTheRunFailedAndTheWalIsCheckpointedBeforeTheReserve) {
  SmallDisk disk("32m");
  NEED_SMALL_DISK(disk);
  const std::string path = disk.path("lab.db");
  RunStore store(path);
  ASSERT_EQ(store.health().reserve_bytes, 8 * kMiB);
  const auto id = store.create_run(new_run("too big"));
  ASSERT_TRUE(store.start_run(id));
  fill(disk.path("other"), 2 * kMiB);
  BigResult big(200000);  // ~6 MiB of traces into 2 MiB
  try {
    store.save_result(id, big.result);
    FAIL() << "a result larger than the free space was stored";
  } catch (const DiskFull& e) {
    EXPECT_EQ(std::string(e.what()).rfind("disk full", 0), 0u) << e.what();
  }
  const auto row = store.get_run(id);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->status, "failed");
  ASSERT_TRUE(row->error);
  EXPECT_NE(row->error->find("disk full: the run's result ("), std::string::npos) << *row->error;
  EXPECT_TRUE(store.channels(id).empty()) << "nothing of the traces was kept";
  EXPECT_EQ(file_bytes(path + ".reserve"), 8 * kMiB) << "the WAL's room was enough: the reserve was not touched";
  // Below the reserve: degraded, saying why; a delete makes room, the WAL is truncated and the
  // reserve comes back.
  EXPECT_EQ(store.health().status, "degraded");
  EXPECT_EQ(store.remove_run(id), RemoveResult::kRemoved);
  EXPECT_EQ(file_bytes(path + "-wal"), 0u) << "checkpointed and truncated after the delete";
  remove_file(disk.path("other"));
  const StoreHealth h = store.health();
  EXPECT_EQ(h.status, "ok") << h.reason;
  EXPECT_EQ(h.reserve_bytes, 8 * kMiB);
}

TEST(StoreSpace, FinalStatesAreStoredWhenOnlyTheReserveHasRoom) {
  SmallDisk disk("24m");
  NEED_SMALL_DISK(disk);
  const std::string path = disk.path("lab.db");
  RunStore store(path);
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 20; ++i) ids.push_back(store.create_run(new_run("r" + std::to_string(i))));
  fill(disk.path("other"), 0);  // not one byte left besides the reserve
  for (const auto id : ids) EXPECT_TRUE(store.finish_run(id, "failed", std::string("disk full: test")));
  for (const auto id : ids) EXPECT_EQ(store.get_run(id)->status, "failed");
  EXPECT_EQ(store.remove_run(ids[0]), RemoveResult::kRemoved);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs WHERE status IN ('queued', 'running')"), 0);
}

TEST(StoreSpace, DeletingASuiteOrAStudyGivesItsSpaceBack) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  RunStore store(path);
  const auto [suite, none] = store.create_suite("paper", "paper", "[]", {});
  (void)none;
  for (int i = 0; i < 5; ++i) stored_big_run(store, 40000, suite);  // ~1.2 MiB each
  NewStudy st;
  st.name = "s";
  st.kind = "grid";
  st.spec_json = "{}";
  st.digest = "d1";
  st.points = 2;
  st.results_digest = "r1";
  std::vector<StudyPointRow> points(2);
  for (std::size_t k = 0; k < points.size(); ++k) {
    points[k].run = new_run("point");
    points[k].run.study_index = static_cast<std::int64_t>(k);
    points[k].run.study_point = "{}";
    points[k].result.status = "completed";
    points[k].result.metrics_json = std::string(300000, ' ') + "{}";  // room to give back
  }
  const auto study = store.import_study(st, points).id;
  const auto grown = file_bytes(path) + file_bytes(path + "-wal");
  ASSERT_GT(grown, 6 * kMiB);
  EXPECT_EQ(store.remove_suite(suite), RemoveResult::kRemoved);
  const auto after_suite = file_bytes(path) + file_bytes(path + "-wal");
  EXPECT_LT(after_suite, grown - 5 * kMiB) << "the suite's pages went back to the file system";
  EXPECT_EQ(store.remove_study(study), RemoveResult::kRemoved);
  EXPECT_LT(file_bytes(path), after_suite - kMiB / 2);
  EXPECT_EQ(file_bytes(path + "-wal"), 0u) << "checkpointed and truncated";
  EXPECT_EQ(scalar(path, "PRAGMA freelist_count"), 0);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs"), 0);
  EXPECT_EQ(store.remove_study(study), RemoveResult::kNotFound);
}

TEST(StudyImport, AllOrNothingAndOncePerSpec) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  RunStore store(path);
  NewStudy st;
  st.name = "merged";
  st.kind = "grid";
  st.spec_json = "{\"name\":\"merged\"}";
  st.digest = "0123456789abcdef";
  st.points = 3;
  st.results_digest = "aaaa";
  std::vector<StudyPointRow> points(3);
  for (std::size_t k = 0; k < points.size(); ++k) {
    points[k].run = new_run("p" + std::to_string(k));
    points[k].run.study_index = static_cast<std::int64_t>(k);
    points[k].run.study_point = "{\"seed\":" + std::to_string(k) + "}";
    points[k].result.status = "completed";
    points[k].result.metrics_json = "{\"e_rms\":1}";
  }
  // A point the schema refuses (a status no run may have) fails the whole import: nothing left.
  auto bad = points;
  bad[2].result.status = "bogus";
  EXPECT_THROW(store.import_study(st, bad), DbError);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM studies"), 0);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs"), 0);
  const ImportResult first = store.import_study(st, points);
  EXPECT_EQ(first.outcome, ImportOutcome::kStored);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs WHERE study_id = " + std::to_string(first.id)), 3);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs WHERE status != 'completed'"), 0);
  const ImportResult again = store.import_study(st, points);
  EXPECT_EQ(again.outcome, ImportOutcome::kAlreadyStored);
  EXPECT_EQ(again.id, first.id);
  st.results_digest = "bbbb";
  const ImportResult other = store.import_study(st, points);
  EXPECT_EQ(other.outcome, ImportOutcome::kConflict);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM studies"), 1);
  EXPECT_EQ(scalar(path, "SELECT count(*) FROM runs"), 3);
  // The database refuses a second merge of one spec even past this check (the partial index).
  Connection c(path, false);
  EXPECT_THROW(c.exec_script("INSERT INTO studies (name, kind, spec, digest, points, status, source, created_at, "
                             "results_digest) VALUES ('x', 'grid', '{}', '0123456789abcdef', 3, 'completed', 'merge', "
                             "'2026-01-01T00:00:00Z', 'cccc')"),
               DbError);
}

namespace {
// Junk over one index page of a database whose WAL is checkpointed: only quick_check can tell.
void damage_an_index(const std::string& path) {
  std::int64_t page = 0, page_size = 0;
  {
    Connection c(path, false);
    c.exec_script("PRAGMA wal_checkpoint(TRUNCATE);");
    auto s = c.prepare("SELECT rootpage FROM sqlite_master WHERE name = 'runs_by_status'");
    ASSERT_TRUE(s.step());
    page = s.int64(0);
    auto p = c.prepare("PRAGMA page_size");
    p.step();
    page_size = p.int64(0);
  }
  std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
  f.seekp((page - 1) * page_size);
  const std::string junk(static_cast<std::size_t>(page_size), '\x5a');
  f.write(junk.data(), static_cast<std::streamsize>(junk.size()));
}
}  // namespace

TEST(Integrity, DamageWhileOpenIsFoundByThePeriodicCheckAndStopsWrites) {
  pealab::test::TempDb tmp;
  const std::string path = tmp.path();
  RunStore::Options o;
  o.integrity_check_s = 0.2;
  RunStore store(path, o);
  for (int i = 0; i < 30; ++i) store.create_run(new_run("r" + std::to_string(i)));
  EXPECT_TRUE(IntegrityWatch::check(path).empty());
  {
    const StoreHealth h = store.health();
    EXPECT_EQ(h.status, "ok");
    EXPECT_TRUE(h.integrity.ok);
    EXPECT_TRUE(h.integrity.checked_at) << "the check at open is the first report";
    EXPECT_DOUBLE_EQ(h.integrity.every_s, 0.2);
  }
  damage_an_index(path);
  EXPECT_FALSE(IntegrityWatch::check(path).empty());
  StoreHealth h;
  // Behaviour, not time: wait (generously) for the watch to report.
  for (int i = 0; i < 300 && (h = store.health()).status == "ok"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(h.status, "degraded");
  EXPECT_NE(h.reason.find("damaged"), std::string::npos) << h.reason;
  EXPECT_NE(h.reason.find("quick_check"), std::string::npos) << h.reason;
  EXPECT_FALSE(h.integrity.ok);
  EXPECT_FALSE(h.integrity.report.empty());
  EXPECT_THROW(store.create_run(new_run("after")), Unavailable);
}

// RunStore and the room on its disk: the reserve file, the low-water mark below which no new work
// is taken, the WAL kept small near it, and the space of deleted rows given back to the file
// system. The order on a full disk matters: the WAL is checkpointed and truncated first (it may
// hold megabytes of frames already in the database file), the reserve is given back only when
// that was not enough, so what the reserve releases is there for the final state or delete that
// needed it, not eaten by a WAL that grows into it.
#include <cinttypes>
#include <cstdio>

#include "db/db_files.hpp"
#include "db/run_store_write.hpp"
#include "db/sqlite.hpp"

namespace pealab::db {

namespace {

constexpr std::uint64_t kSpare = 1 << 20;  // left free when the reserve is re-created

std::string mib(std::uint64_t bytes) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f MiB", static_cast<double>(bytes) / (1024.0 * 1024.0));
  return buf;
}

// PRAGMA wal_checkpoint(TRUNCATE): every frame into the database file, the WAL truncated to zero
// bytes. False when it could not finish (a reader on an older snapshot, or no room to grow the
// database file for the frames).
bool checkpoint_truncate(Connection& c) {
  int log = 0, done = 0;
  const int rc = sqlite3_wal_checkpoint_v2(c.handle(), "main", SQLITE_CHECKPOINT_TRUNCATE, &log, &done);
  return rc == SQLITE_OK;
}

std::int64_t pragma_int(Connection& c, const char* sql) {
  auto s = c.prepare(sql);
  return s.step() ? s.int64(0) : 0;
}

}  // namespace

std::string RunStore::space_problem_locked() {
  const std::uint64_t r = options_.reserve_bytes;
  if (r == 0) return full_;  // no reserve: only a write that did not fit says so (until a delete)
  auto free = free_bytes(path_);
  if (!free) return {};  // cannot tell: do not refuse
  std::uint64_t held = file_bytes(reserve_path_);
  // The reserve comes back first, as soon as it fits with a little to spare: final states and
  // deletes need it more than new work needs the room.
  if (held < r && *free >= r + kSpare) {
    if (allocate_file(reserve_path_, r)) {
      held = r;
      free = free_bytes(path_);
      if (!free) return {};
    }
  }
  if (held >= r && *free >= r) {
    full_.clear();
    return {};
  }
  full_ = "disk full: " + mib(*free) + " free on the file system of '" + path_ + "'" +
          (held >= r ? ", less than the " + mib(r) + " kept free besides the reserve"
                     : "; the store cannot hold its " + mib(r) + " reserve (it needs " + mib(r + kSpare) +
                           " free to re-create it)") +
          ": no new work is taken; final states and deletes are still stored (delete runs, suites or studies to "
          "make room)";
  return full_;
}

void RunStore::require_room() {
  std::lock_guard state(state_mutex_);
  check_file_locked();
  if (!writable_) throw Unavailable("the database is " + status_ + ": " + reason_);
  if (std::string why = space_problem_locked(); !why.empty()) throw DiskFull(why);
}

bool RunStore::make_room_locked(int step) {
  if (step == 0) {
    const std::uint64_t wal = file_bytes(path_ + "-wal");
    return checkpoint_truncate(*writer_) && wal > 0;
  }
  if (step == 1) {
    const bool had = remove_file(reserve_path_);
    checkpoint_truncate(*writer_);  // may not have fitted without the reserve's room
    return had;
  }
  return false;
}

void RunStore::bound_wal_locked() {
  const std::uint64_t r = options_.reserve_bytes;
  const std::uint64_t wal = file_bytes(path_ + "-wal");
  if (wal == 0) return;
  const auto free = free_bytes(path_);
  if (free && (*free < 2 * r + wal || wal > *free)) checkpoint_truncate(*writer_);
}

void RunStore::give_back_space_locked() {
  // Freed pages go back to the file system a few MiB at a time, each step's WAL checkpointed and
  // truncated, so giving space back never needs much space. Failures lose nothing (the delete is
  // committed); the next delete tries again.
  try {
    std::int64_t free_pages = pragma_int(*writer_, "PRAGMA freelist_count");
    while (free_pages > 0) {
      writer_->exec_script("PRAGMA incremental_vacuum(2048);");
      checkpoint_truncate(*writer_);
      const std::int64_t left = pragma_int(*writer_, "PRAGMA freelist_count");
      if (left >= free_pages) break;
      free_pages = left;
    }
  } catch (const DbError&) {
  }
  // The checkpoint copies committed pages into the database file, which may have to grow first:
  // on a full disk that room is the reserve's (re-created below once the space is back).
  if (!checkpoint_truncate(*writer_) && file_bytes(path_ + "-wal") > 0 && remove_file(reserve_path_))
    checkpoint_truncate(*writer_);
  std::lock_guard state(state_mutex_);
  if (options_.reserve_bytes == 0) full_.clear();
  space_problem_locked();  // the reserve again, if it was given back and there is room now
}

}  // namespace pealab::db

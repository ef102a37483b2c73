#pragma once
// RunStore::write, the one door of every write (private to db/: included by the RunStore's own
// .cpp files). Checks that the file is still ours and, for new work, that there is room; on a
// full disk a final state or a delete is tried again after the WAL is checkpointed and
// truncated, and again after the reserve is given back (run_store_space.cpp).
#include <type_traits>

#include "db/run_store.hpp"
#include "db/sqlite.hpp"

namespace pealab::db {

template <class F>
auto RunStore::write(F&& f, Need need) {
  std::lock_guard lock(writer_mutex_);
  {
    std::lock_guard state(state_mutex_);
    check_file_locked();
    if (!writable_) throw Unavailable("the database is " + status_ + ": " + reason_);
    if (need == Need::kNewWork)
      if (std::string why = space_problem_locked(); !why.empty()) throw DiskFull(why);
  }
  for (int room = 0;; ) {
    try {
      if constexpr (std::is_void_v<decltype(f(*writer_))>) {
        f(*writer_);
        bound_wal_locked();
        return;
      } else {
        auto result = f(*writer_);
        bound_wal_locked();
        return result;
      }
    } catch (const DbError& e) {
      const int code = e.code() & 0xff;
      if (code == SQLITE_READONLY) {
        // e.g. SQLITE_READONLY_DBMOVED: the file went away under us.
        std::lock_guard state(state_mutex_);
        degrade_locked("degraded", std::string("the database became read-only while serving: ") + e.what());
        throw Unavailable("the database is " + status_ + ": " + reason_);
      }
      if (code != SQLITE_FULL) throw;
      std::string why;
      {
        std::lock_guard state(state_mutex_);
        full_ = "disk full: a write did not fit on the file system of '" + path_ + "' (" + e.what() +
                "); delete runs, suites or studies to make room";
        why = full_;
      }
      if (need != Need::kFinal) throw DiskFull(why);
      // A final state or a delete: first the WAL's room, then the reserve's, trying after each.
      bool gained = false;
      while (room < 2 && !gained) gained = make_room_locked(room++);
      if (!gained) throw DiskFull(why);
    }
  }
}

}  // namespace pealab::db

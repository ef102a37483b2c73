#pragma once
// The periodic health check of an open database: PRAGMA quick_check (every page read, every
// b-tree and index checked for structure, not the slower full integrity_check) on a connection
// and a thread of its own, at the lowest CPU priority, so a damaged file is noticed while the
// server runs instead of at its next start. Cost is bounded: a check that takes longer than 1 %
// of the interval stretches the interval to 100 times its duration (at most 1 % of one core,
// whatever the file's size); a check never holds the writer (it reads a WAL snapshot).
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "db/run_store.hpp"

namespace pealab::db {

class IntegrityWatch {
 public:
  /// Checks `path` every `every_s` seconds, the first one `every_s` after construction (the
  /// store checked at open; `first` is that check). `on_damage(report)` runs on the watch's
  /// thread, once, when a check finds damage; checking stops then.
  IntegrityWatch(std::string path, double every_s, IntegrityReport first,
                 std::function<void(const std::string& report)> on_damage);
  ~IntegrityWatch();  ///< stops and joins the thread (a check under way finishes first)
  IntegrityWatch(const IntegrityWatch&) = delete;
  IntegrityWatch& operator=(const IntegrityWatch&) = delete;

  IntegrityReport report() const;

  /// One quick_check of `path` on a fresh read-only connection: empty when it is sound, else
  /// the findings (at most `max_findings`, joined by "; "). Throws DbError when it cannot run
  /// for another reason than damage (busy, I/O).
  static std::string check(const std::string& path, int max_findings = 10);

 private:
  void loop();

  std::string path_;
  double every_s_;
  std::function<void(const std::string&)> on_damage_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool stop_ = false;
  IntegrityReport report_;
  std::thread thread_;
};

/// ISO 8601 UTC now, to the millisecond (as the database's own timestamps).
std::string utc_now();

}  // namespace pealab::db

#include "db/integrity_watch.hpp"

#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <ctime>

#include "db/sqlite.hpp"

namespace pealab::db {

std::string utc_now() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

std::string IntegrityWatch::check(const std::string& path, int max_findings) {
  // A fresh connection: nothing read before the check can hide a page that changed on disk.
  std::string findings;
  try {
    Connection c(path, Connection::Mode::kReadOnly);
    auto s = c.prepare("PRAGMA quick_check(" + std::to_string(std::max(1, max_findings)) + ")");
    while (s.step()) {
      const std::string row = s.text(0);
      if (row != "ok") findings += (findings.empty() ? "" : "; ") + row;
    }
  } catch (const DbError& e) {
    const int code = e.code() & 0xff;
    if (code != SQLITE_CORRUPT && code != SQLITE_NOTADB) throw;
    findings = e.what();
  }
  return findings.substr(0, 600);
}

IntegrityWatch::IntegrityWatch(std::string path, double every_s, IntegrityReport first,
                               std::function<void(const std::string&)> on_damage)
    : path_(std::move(path)), every_s_(every_s), on_damage_(std::move(on_damage)), report_(std::move(first)) {
  report_.every_s = every_s_;
  thread_ = std::thread([this] { loop(); });
}

IntegrityWatch::~IntegrityWatch() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

IntegrityReport IntegrityWatch::report() const {
  std::lock_guard lock(mutex_);
  return report_;
}

void IntegrityWatch::loop() {
  // The lowest priority for this thread only (Linux: a thread's nice value is its own).
  ::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), 19);
  double wait_s = every_s_;
  for (;;) {
    {
      std::unique_lock lock(mutex_);
      if (cv_.wait_for(lock, std::chrono::duration<double>(wait_s), [&] { return stop_; })) return;
    }
    const auto t0 = std::chrono::steady_clock::now();
    std::string findings, failure;
    try {
      findings = check(path_);
    } catch (const std::exception& e) {
      failure = e.what();
    }
    const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    wait_s = std::max(every_s_, 100.0 * took);
    {
      std::lock_guard lock(mutex_);
      report_.took_s = took;
      report_.every_s = wait_s;
      if (failure.empty()) {
        report_.checked_at = utc_now();
        report_.ok = findings.empty();
        report_.report = findings;
      } else {
        report_.report = "the last check could not run: " + failure.substr(0, 300);
      }
    }
    if (!findings.empty()) {
      on_damage_(findings);
      return;
    }
  }
}

}  // namespace pealab::db

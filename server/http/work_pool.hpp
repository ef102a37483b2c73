#pragma once
// A bounded pool of threads for request work that may block: database reads and writes, trace
// assembly, run stops. The network I/O threads only parse, post here and write answers, so a
// big trace or a result being saved never delays /api/health. The queue is bounded: when
// `max_pending` jobs are queued or running, post() refuses (the session answers 503 with
// Retry-After) instead of growing without limit.
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace pealab::http {

class WorkPool {
 public:
  /// `threads` >= 1; `nice` > 0 lowers the threads' scheduling priority (Linux, per thread),
  /// so CPU-bound answers yield to the I/O threads.
  WorkPool(std::string name, int threads, std::size_t max_pending, int nice = 0);
  ~WorkPool();  ///< join()
  WorkPool(const WorkPool&) = delete;
  WorkPool& operator=(const WorkPool&) = delete;

  /// Queues `job`; false (and `job` not run) when the pool already holds max_pending jobs.
  bool post(std::function<void()> job);
  /// Waits for every queued job and stops the threads (idempotent).
  void join();

  /// Runs task(0) .. task(n - 1) and returns when all have run (rethrowing the first exception).
  /// On one of a pool's threads, up to threads - 1 helpers are posted to that pool and take
  /// tasks as they become free; the caller takes tasks too and never waits for a helper that has
  /// not started, so a busy pool (or a full queue) only means the caller runs the tasks itself.
  /// Elsewhere the tasks run on the caller, in order.
  static void parallel_for(std::size_t n, const std::function<void(std::size_t)>& task);

  /// Jobs queued or running.
  std::size_t pending() const noexcept { return pending_.load(); }
  std::size_t max_pending() const noexcept { return max_pending_; }
  std::size_t refused() const noexcept { return refused_.load(); }
  const std::string& name() const noexcept { return name_; }

 private:
  std::string name_;
  std::size_t max_pending_;
  std::atomic<std::size_t> pending_{0}, refused_{0};
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> jobs_;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
  std::size_t thread_count_ = 0;
};

}  // namespace pealab::http

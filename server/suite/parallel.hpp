#pragma once
// A minimal deterministic parallel-for: items are claimed from an atomic counter and every
// result is written to its own index, so the outcome never depends on thread timing.
#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace pealab::suite {

/// Worker threads to use: `requested`, or all hardware threads when 0.
inline unsigned worker_count(unsigned requested) {
  if (requested > 0) return requested;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw ? hw : 1;
}

/// Calls f(i) for i in [0, n) on up to `threads` threads (the caller's thread included).
/// Rethrows the first exception after all workers have stopped.
template <class F>
void parallel_for(std::size_t n, unsigned threads, F&& f) {
  std::atomic<std::size_t> next{0};
  std::exception_ptr error;
  std::mutex error_mutex;
  auto work = [&] {
    for (std::size_t i; (i = next.fetch_add(1)) < n;) {
      try {
        f(i);
      } catch (...) {
        std::lock_guard lock(error_mutex);
        if (!error) error = std::current_exception();
      }
    }
  };
  const unsigned t = std::max(1u, std::min<unsigned>(threads, static_cast<unsigned>(n)));
  std::vector<std::thread> pool;
  for (unsigned k = 1; k < t; ++k) pool.emplace_back(work);
  work();
  for (auto& th : pool) th.join();
  if (error) std::rethrow_exception(error);
}

/// A fixed set of worker threads that runs batches of jobs submitted by several callers at once
/// (e.g. one search per seed): each caller waits for its own batch, the workers take jobs from
/// every batch in submission order. Each job writes its own result, so outcomes never depend on
/// which worker ran what.
class JobPool {
 public:
  explicit JobPool(unsigned threads) {
    for (unsigned k = 0; k < std::max(1u, threads); ++k) workers_.emplace_back([this] { work(); });
  }
  ~JobPool() {
    {
      std::lock_guard lock(mutex_);
      stopping_ = true;
    }
    ready_.notify_all();
    for (auto& w : workers_) w.join();
  }
  JobPool(const JobPool&) = delete;
  JobPool& operator=(const JobPool&) = delete;

  /// Calls f(i) for i in [0, n) on the workers and waits for all of them; rethrows the first
  /// exception of the batch.
  void run(std::size_t n, const std::function<void(std::size_t)>& f) {
    if (n == 0) return;
    Batch b{&f, n, {}, {}};
    {
      std::lock_guard lock(mutex_);
      for (std::size_t i = 0; i < n; ++i) queue_.push_back({&b, i});
    }
    ready_.notify_all();
    std::unique_lock lock(mutex_);
    b.done.wait(lock, [&] { return b.left == 0; });
    if (b.error) std::rethrow_exception(b.error);
  }

 private:
  struct Batch {
    const std::function<void(std::size_t)>* f;
    std::size_t left;
    std::exception_ptr error;
    std::condition_variable done;
  };
  struct Job {
    Batch* batch;
    std::size_t index;
  };
  void work() {
    std::unique_lock lock(mutex_);
    while (true) {
      ready_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping, nothing left
      const Job job = queue_.front();
      queue_.pop_front();
      lock.unlock();
      std::exception_ptr error;
      try {
        (*job.batch->f)(job.index);
      } catch (...) {
        error = std::current_exception();
      }
      lock.lock();
      if (error && !job.batch->error) job.batch->error = error;
      if (--job.batch->left == 0) job.batch->done.notify_all();
    }
  }
  std::mutex mutex_;
  std::condition_variable ready_;
  std::deque<Job> queue_;
  bool stopping_ = false;
  std::vector<std::thread> workers_;
};

}  // namespace pealab::suite

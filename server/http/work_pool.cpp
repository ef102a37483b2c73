#include "http/work_pool.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

#include <algorithm>
#include <exception>
#include <memory>

namespace pealab::http {

namespace {
thread_local WorkPool* t_pool = nullptr;  // the pool whose thread this is
}  // namespace

WorkPool::WorkPool(std::string name, int threads, std::size_t max_pending, int nice)
    : name_(std::move(name)),
      max_pending_(std::max<std::size_t>(1, max_pending)),
      thread_count_(static_cast<std::size_t>(std::max(1, threads))) {
  for (std::size_t i = 0; i < thread_count_; ++i)
    threads_.emplace_back([this, nice] {
      t_pool = this;
      pthread_setname_np(pthread_self(), name_.substr(0, 15).c_str());  // visible in top -H, /proc
      // On Linux a nice value is per thread (setpriority on the thread id).
      if (nice > 0) (void)::setpriority(PRIO_PROCESS, static_cast<id_t>(::syscall(SYS_gettid)), nice);
      for (;;) {
        std::function<void()> job;
        {
          std::unique_lock lock(mutex_);
          cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
          if (jobs_.empty()) return;  // stopping, and everything queued is done
          job = std::move(jobs_.front());
          jobs_.pop_front();
        }
        try {
          job();
        } catch (...) {  // jobs answer their own errors; a stray exception must not end the thread
        }
        pending_.fetch_sub(1);
      }
    });
}

WorkPool::~WorkPool() { join(); }

bool WorkPool::post(std::function<void()> job) {
  if (pending_.fetch_add(1) >= max_pending_) {
    pending_.fetch_sub(1);
    refused_.fetch_add(1);
    return false;
  }
  {
    std::lock_guard lock(mutex_);
    if (stopping_) {
      pending_.fetch_sub(1);
      return false;
    }
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
  return true;
}

void WorkPool::join() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
  }
  cv_.notify_all();
  for (auto& t : threads_)
    if (t.joinable() && t.get_id() != std::this_thread::get_id()) t.join();
  threads_.clear();
}

void WorkPool::parallel_for(std::size_t n, const std::function<void(std::size_t)>& task) {
  if (n == 0) return;
  // Shared with the helpers, which may start after the caller has returned: they then find no
  // task left and touch only this state (task is called only for an index claimed below n, and
  // the caller returns only once every claimed index is done).
  struct State {
    std::atomic<std::size_t> next{0};
    std::size_t n = 0, done = 0;
    const std::function<void(std::size_t)>* task = nullptr;
    std::exception_ptr error;
    std::mutex mutex;
    std::condition_variable cv;
  };
  auto s = std::make_shared<State>();
  s->n = n;
  s->task = &task;
  const auto work = [s] {
    for (std::size_t i; (i = s->next.fetch_add(1)) < s->n;) {
      std::exception_ptr error;
      try {
        (*s->task)(i);
      } catch (...) {
        error = std::current_exception();
      }
      std::lock_guard lock(s->mutex);
      if (error && !s->error) s->error = error;
      if (++s->done == s->n) s->cv.notify_all();
    }
  };
  // Helpers only while a thread is idle (fewer jobs than threads): a waiting request keeps its
  // place in the queue, and a helper never counts as a refused request.
  if (WorkPool* pool = t_pool; pool && n > 1)
    for (std::size_t h = 0; h + 1 < std::min(n, pool->thread_count_); ++h)
      if (pool->pending() >= pool->thread_count_ || !pool->post(work)) break;
  work();
  std::unique_lock lock(s->mutex);
  s->cv.wait(lock, [&] { return s->done == s->n; });
  if (s->error) std::rethrow_exception(s->error);
}

}  // namespace pealab::http

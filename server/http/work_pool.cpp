#include "http/work_pool.hpp"

#include <pthread.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>

namespace pealab::http {

WorkPool::WorkPool(std::string name, int threads, std::size_t max_pending, int nice)
    : name_(std::move(name)), max_pending_(std::max<std::size_t>(1, max_pending)) {
  for (int i = 0; i < std::max(1, threads); ++i)
    threads_.emplace_back([this, nice] {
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

}  // namespace pealab::http

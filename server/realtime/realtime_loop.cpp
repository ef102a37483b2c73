// RealtimeLoop: the periodic thread of a hardware run (realtime_loop.hpp). Absolute deadlines on
// CLOCK_MONOTONIC, so the period never drifts by the body's duration or by wake-up jitter.
#include "realtime/realtime_loop.hpp"
#include "realtime/monotonic_clock.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/syscall.h>
#include <unistd.h>
#include <time.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <exception>
#include <stdexcept>
#include <thread>

namespace pealab::realtime {

namespace {

constexpr std::int64_t kNsPerS = 1'000'000'000;
using realtime::monotonic_ns;

timespec to_timespec(std::int64_t ns) noexcept {
  timespec ts{};
  ts.tv_sec = static_cast<time_t>(ns / kNsPerS);
  ts.tv_nsec = static_cast<long>(ns % kNsPerS);
  return ts;
}

// Sleeps until the absolute time t (CLOCK_MONOTONIC); a signal's EINTR resumes the same sleep.
void sleep_until(std::int64_t t) noexcept {
  const timespec ts = to_timespec(t);
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::string errno_text(int err) { return std::strerror(err); }

// mlockall is process-wide: the first loop to lock it and the last to finish unlock it.
std::atomic<int> g_locked_loops{0};

}  // namespace

RealtimeLoop::RealtimeLoop(RealtimeOptions options) : options_(options) {
  if (!(options_.dt_s > 0.0) || !std::isfinite(options_.dt_s) || options_.dt_s > 10.0)
    throw std::invalid_argument("realtime: dt_s must be in (0, 10] s");
  if (options_.fifo_priority < 0 || options_.fifo_priority > 99)
    throw std::invalid_argument("realtime: fifo_priority must be 0 (off) or 1..99");
  if (options_.max_consecutive_overruns < 0)
    throw std::invalid_argument("realtime: max_consecutive_overruns must be >= 0");
}

std::vector<std::string> setup_realtime_thread(int fifo_priority, int cpu) {
  std::vector<std::string> notes;
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    if (const int rc = pthread_setaffinity_np(pthread_self(), sizeof(set), &set); rc != 0)
      notes.push_back("pinning to CPU " + std::to_string(cpu) + " refused (" + errno_text(rc) + "): running on any CPU");
  }
  bool fifo = false;
  if (fifo_priority > 0) {
    sched_param sp{};
    sp.sched_priority = fifo_priority;
    if (const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp); rc != 0)
      notes.push_back("SCHED_FIFO priority " + std::to_string(fifo_priority) + " refused (" + errno_text(rc) +
                      "): running SCHED_OTHER");
    else
      fifo = true;
  }
  if (!fifo) {
    // Without real-time priority: ask the fair scheduler (EEVDF, Linux 6.12 on) for its shortest
    // slice, 0.1 ms. A thread that runs a few microseconds per sample then gets an early virtual
    // deadline and preempts a neighbour running a long slice when it wakes, instead of waiting
    // for that slice to end (milliseconds). Needs no privilege; older kernels ignore the slice.
    // Measured side by side: web/docs/results/performance.md, "Real-time loop".
    struct {  // the kernel's struct sched_attr, version 0 (48 bytes; glibc 2.36 has no wrapper)
      std::uint32_t size, sched_policy;
      std::uint64_t sched_flags;
      std::int32_t sched_nice;
      std::uint32_t sched_priority;
      std::uint64_t sched_runtime, sched_deadline, sched_period;
    } attr{};
    static_assert(sizeof(attr) == 48);
    attr.size = sizeof(attr);
    attr.sched_nice = getpriority(PRIO_PROCESS, static_cast<id_t>(gettid()));  // keep the thread's nice
    attr.sched_policy = SCHED_OTHER;
    attr.sched_runtime = 100'000;
    (void)syscall(SYS_sched_setattr, 0, &attr, 0U);
  }
  // Timer slack 1 ns: a SCHED_OTHER thread's absolute sleeps would otherwise end up to 50 us
  // late by design (the kernel's default slack; SCHED_FIFO threads have none).
  (void)prctl(PR_SET_TIMERSLACK, 1UL, 0UL, 0UL, 0UL);
  // Touch a stack region now so the loop does not fault it in (locked once touched).
  volatile char stack[64 * 1024];
  for (std::size_t i = 0; i < sizeof(stack); i += 4096) stack[i] = 0;
  return notes;
}

// Runs on the loop's own thread before the first sample; every refusal is one note.
void RealtimeLoop::setup_thread() {
  if (options_.lock_memory) {
    if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0) {
      locked_memory_ = true;
      g_locked_loops.fetch_add(1);
    } else {
      notes_.push_back("mlockall refused (" + errno_text(errno) + "): memory not locked, page faults possible");
    }
  }
  for (auto& n : setup_realtime_thread(options_.fifo_priority, options_.cpu)) notes_.push_back(std::move(n));
}

RealtimeLoop::~RealtimeLoop() {
  if (!thread_.joinable()) return;
  {
    std::lock_guard lock(mutex_);
    cancelled_ = true;
  }
  cv_.notify_all();
  thread_.join();
}

void RealtimeLoop::prepare() {
  if (thread_.joinable()) return;
  wake_.reset();
  exec_.reset();
  round_trip_.reset();
  notes_.clear();
  samples_.store(0, std::memory_order_relaxed);
  overruns_.store(0, std::memory_order_relaxed);
  locked_memory_ = false;
  ready_ = cancelled_ = false;
  body_ = nullptr;
  stop_ = nullptr;
  first_ = nullptr;
  error_ = nullptr;
  thread_ = std::thread([this] { thread_main(); });
  std::unique_lock lock(mutex_);
  cv_.wait(lock, [&] { return ready_; });
}

void RealtimeLoop::thread_main() {
  setup_thread();
  const Body* body = nullptr;
  const std::atomic<bool>* stop = nullptr;
  const std::function<void()>* first = nullptr;
  {
    std::unique_lock lock(mutex_);
    ready_ = true;
    cv_.notify_all();
    cv_.wait(lock, [&] { return body_ != nullptr || cancelled_; });
    body = body_;
    stop = stop_;
    first = first_;
  }
  if (body) {
    try {
      if (first && *first) (*first)();
      end_ = loop(*body, *stop);
    } catch (...) {
      error_ = std::current_exception();
    }
  }
  if (locked_memory_ && g_locked_loops.fetch_sub(1) == 1) munlockall();
}

LoopEnd RealtimeLoop::run(const Body& body, const std::atomic<bool>& stop, const std::function<void()>& first) {
  prepare();
  {
    std::lock_guard lock(mutex_);
    body_ = &body;
    stop_ = &stop;
    first_ = &first;
  }
  cv_.notify_all();
  thread_.join();
  if (error_) std::rethrow_exception(error_);
  return end_;
}

// The loop itself, on the prepared thread: its first period starts now.
LoopEnd RealtimeLoop::loop(const Body& body, const std::atomic<bool>& stop) {
  const auto dt = static_cast<std::int64_t>(std::llround(options_.dt_s * 1e9));
  const int max_over = options_.max_consecutive_overruns;
  int consecutive = 0;
  std::int64_t previous_late = 0;  // how late the previous sample finished (0: on time)
  std::int64_t scheduled = monotonic_ns() + dt;
  for (std::int64_t k = 0;; ++k) {
    sleep_until(scheduled);
    const std::int64_t woke = monotonic_ns();
    wake_.add(woke - scheduled);
    if (stop.load(std::memory_order_relaxed)) return LoopEnd::kStopped;
    const std::int64_t deadline = scheduled + dt;
    std::int64_t round_trip = -1;
    const Tick tick = body(k, deadline, round_trip);
    const std::int64_t finished = monotonic_ns();
    exec_.add(finished - woke);
    if (round_trip >= 0) round_trip_.add(round_trip);
    samples_.store(k + 1, std::memory_order_relaxed);
    if (finished > deadline) {
      overruns_.store(overruns_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
      // Toward the policy only while the loop is not catching up (realtime_loop.hpp): a sample
      // that started late because an earlier one stalled, and is less late than that one by
      // more than a tenth of a period, resets the count.
      const std::int64_t late = finished - deadline;
      if (late > previous_late - dt / 10) {
        if (max_over > 0 && ++consecutive >= max_over) return LoopEnd::kOverruns;
      } else {
        consecutive = 0;
      }
      previous_late = late;
    } else {
      consecutive = 0;
      previous_late = 0;
    }
    if (tick == Tick::kDone) return LoopEnd::kDone;
    scheduled = deadline;  // absolute: t_{k+1} = t_0 + (k+1) dt, never re-based on `finished`
  }
}

TimingReport RealtimeLoop::report() const {
  TimingReport r;
  r.wake_latency_us = wake_.percentiles();
  r.exec_us = exec_.percentiles();
  r.round_trip_us = round_trip_.percentiles();
  r.samples = samples_.load(std::memory_order_relaxed);
  r.overruns = overruns_.load(std::memory_order_relaxed);
  r.histogram_bin_us = kReportBinUs;
  r.wake_latency_histogram = wake_.coarse(kReportBinUs, kReportBins);
  r.setup_notes = notes_;
  return r;
}

std::int64_t RealtimeLoop::samples_done() const noexcept { return samples_.load(std::memory_order_relaxed); }
std::int64_t RealtimeLoop::overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }

}  // namespace pealab::realtime

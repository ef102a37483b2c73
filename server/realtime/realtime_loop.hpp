#pragma once
// RealtimeLoop: one thread, periodic at dt with absolute deadlines on CLOCK_MONOTONIC
// (clock_nanosleep TIMER_ABSTIME). Setup locks memory (mlockall), takes SCHED_FIFO and pins a
// CPU when the options ask for it and the process is permitted; each refusal falls back and is
// reported once in `setup_notes()` (never logged from inside the loop).
//
// Two phases, so that nothing slow happens between telling a far side to begin and the first
// sample (a far side's watchdog counts from its begin): prepare() starts the thread and does the
// whole setup (thread creation, mlockall, which faults in every mapped page, SCHED_FIFO, pinning,
// a prefaulted stack); the caller then starts the far side, and run() hands the body to the
// waiting thread, whose first period begins at once.
//
// Per sample it measures wake-up latency (actual wake - scheduled deadline) and execution time
// (the body's duration, read -> write), into preallocated histograms (LatencyHistogram, readable
// live from another thread); the body reports the I/O round trip. Nothing inside the loop
// allocates, locks or logs.
#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "realtime/latency_histogram.hpp"

namespace pealab::realtime {

struct RealtimeOptions {
  double dt_s = 2e-4;          ///< period
  bool lock_memory = true;     ///< mlockall(MCL_CURRENT | MCL_FUTURE) for the run
  int fifo_priority = 0;       ///< SCHED_FIFO priority 1..99; 0 = leave the scheduler alone
  int cpu = -1;                ///< pin to this CPU; -1 = no pinning
  /// Overrun policy: 0 = count and go on; N > 0 = stop with kOverruns after N consecutive overruns
  /// while the loop is not catching up. Every sample that finishes after its deadline is an
  /// overrun (counted); it adds to the N in a row only when it is no less late than the sample
  /// before it, give or take a tenth of a period. So a loop that cannot keep dt (each sample as
  /// late or later than the last) stops after N, while one stall (the thread preempted for a few
  /// periods) costs a burst of overruns whose lateness shrinks by about a period per sample as
  /// the loop catches up, and does not stop it: a far side's watchdog bounds how long a stall may be.
  int max_consecutive_overruns = 0;
};

/// What a run stores as `timing` (GET /api/runs/{id}.timing).
struct TimingReport {
  Percentiles wake_latency_us, exec_us, round_trip_us;
  std::int64_t samples = 0, overruns = 0, lost = 0, late = 0;  ///< lost/late: the caller copies StageIo::counters()
  /// Wake-up latency histogram: bins of `histogram_bin_us`, the last bin collects the rest.
  double histogram_bin_us = 5.0;
  std::vector<std::int64_t> wake_latency_histogram;
  std::vector<std::string> setup_notes;  ///< e.g. "SCHED_FIFO refused (EPERM): running SCHED_OTHER"
};

/// The per-thread part of a real-time setup, on the calling thread: pins it to `cpu` (-1: no
/// pinning), takes SCHED_FIFO at `fifo_priority` (0: leave the scheduler alone), sets a 1 ns
/// timer slack and touches 64 KiB of stack. Returns one note per refusal (the thread goes on
/// without it). RealtimeLoop's thread and `pealab plantd --rt-priority/--rt-cpu` use it.
std::vector<std::string> setup_realtime_thread(int fifo_priority, int cpu);

/// What the body returns for each sample.
enum class Tick { kContinue, kDone };

/// The reason a loop ended.
enum class LoopEnd { kDone, kOverruns, kStopped };

class RealtimeLoop {
 public:
  explicit RealtimeLoop(RealtimeOptions options);
  /// Ends a prepared thread that was never given a body.
  ~RealtimeLoop();
  RealtimeLoop(const RealtimeLoop&) = delete;
  RealtimeLoop& operator=(const RealtimeLoop&) = delete;

  /// Setup, before the far side begins: starts the loop's thread and waits until it has locked
  /// memory, taken its scheduling class and CPU and touched its stack (refusals: setup notes).
  /// Allocations made after it are locked and faulted in when made. run() calls it when the
  /// caller did not. Throws std::system_error when no thread can be started.
  void prepare();

  /// Runs `body(k, deadline_ns)` once per period on the prepared thread and joins it. `body` returns
  /// kDone to end; it may set `round_trip_ns` (>= 0) for the I/O of its sample. `stop` ends the
  /// loop at the next period. Histograms are preallocated before the first sample.
  ///
  /// Sample k is scheduled at t_k = t_0 + k dt (t_0: one period after the call); `deadline_ns`
  /// is t_{k+1}, the end of the sample's period: a body returning after it is an overrun. The
  /// schedule never slips: after an overrun the next wake-up is immediate (its latency counts).
  /// An exception thrown by `body` ends the loop and is rethrown from run() after the join.
  ///
  /// `first`, when given, runs once on the loop's thread right before its first period: what
  /// must precede the first sample closely (a stage's begin packet, whose far side arms its
  /// watchdog). An exception from it ends run() like one from the body.
  using Body = std::function<Tick(std::int64_t k, std::int64_t deadline_ns, std::int64_t& round_trip_ns)>;
  LoopEnd run(const Body& body, const std::atomic<bool>& stop, const std::function<void()>& first = {});

  /// Figures of the last run() (call after it returned).
  TimingReport report() const;
  /// Live view while running: samples done and overruns so far (relaxed atomics).
  std::int64_t samples_done() const noexcept;
  std::int64_t overruns() const noexcept;
  /// Live view while running (any thread): the loop's own histograms.
  const LatencyHistogram& wake_latency() const noexcept { return wake_; }
  const LatencyHistogram& exec_time() const noexcept { return exec_; }
  const LatencyHistogram& round_trip() const noexcept { return round_trip_; }
  /// The stored and live `histogram` of wake-up latency: 5 us bins from 0 to 1 ms, the last
  /// bin collects the rest.
  static constexpr double kReportBinUs = 5.0;
  static constexpr std::size_t kReportBins = 200;

 private:
  void setup_thread();  // mlockall / SCHED_FIFO / pinning, on the loop's thread; fills notes_
  void thread_main();   // setup, then waits for run()'s body (or the destructor) and loops
  LoopEnd loop(const Body& body, const std::atomic<bool>& stop);

  RealtimeOptions options_;
  // The hand-over between prepare()/run() and the loop's thread (outside the loop only).
  std::mutex mutex_;
  std::condition_variable cv_;
  std::thread thread_;
  bool ready_ = false;      // setup done
  bool cancelled_ = false;  // the destructor came before a body
  const Body* body_ = nullptr;
  const std::atomic<bool>* stop_ = nullptr;
  const std::function<void()>* first_ = nullptr;
  LoopEnd end_ = LoopEnd::kDone;
  std::exception_ptr error_;
  LatencyHistogram wake_, exec_, round_trip_;
  std::vector<std::string> notes_;
  bool locked_memory_ = false;
  std::atomic<std::int64_t> samples_{0}, overruns_{0};
};

}  // namespace pealab::realtime

// RealtimeLoop behaviour that could fail: sample count, absolute monotone deadlines, the overrun
// policy with a body slower than the period, the stop flag, exceptions. No timing thresholds.
#include "realtime/realtime_loop.hpp"
#include "realtime/monotonic_clock.hpp"

#include <gtest/gtest.h>
#include <time.h>

#include <sched.h>

#include <fstream>
#include <numeric>
#include <string>
#include <stdexcept>
#include <thread>
#include <vector>

namespace {

using pealab::realtime::LoopEnd;
using pealab::realtime::RealtimeLoop;
using pealab::realtime::RealtimeOptions;
using pealab::realtime::Tick;

using pealab::realtime::monotonic_ns;

void busy_until(std::int64_t t) {
  while (monotonic_ns() < t) {
  }
}

RealtimeOptions options(double dt, int max_overruns = 0) {
  RealtimeOptions o;
  o.dt_s = dt;
  o.lock_memory = false;
  o.max_consecutive_overruns = max_overruns;
  return o;
}

TEST(RealtimeLoop, RunsUntilTheBodySaysDoneWithConsecutiveIndicesAndExactDeadlines) {
  RealtimeLoop loop(options(1e-3));
  std::vector<std::int64_t> ks, deadlines, entered;
  ks.reserve(100);
  deadlines.reserve(100);
  entered.reserve(100);
  std::atomic<bool> stop{false};
  const auto end = loop.run(
      [&](std::int64_t k, std::int64_t deadline, std::int64_t& rt) {
        ks.push_back(k);
        deadlines.push_back(deadline);
        entered.push_back(monotonic_ns());
        rt = 1000 * (k + 1);  // 1 .. 50 us
        return k == 49 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kDone);
  ASSERT_EQ(ks.size(), 50u);
  for (std::size_t i = 0; i < ks.size(); ++i) EXPECT_EQ(ks[i], static_cast<std::int64_t>(i));
  for (std::size_t i = 1; i < deadlines.size(); ++i) {
    EXPECT_EQ(deadlines[i] - deadlines[i - 1], 1'000'000) << "absolute schedule: t_k = t_0 + k dt, at " << i;
    // The body runs inside its own period: after t_k = deadline - dt.
    EXPECT_GE(entered[i], deadlines[i] - 1'000'000) << i;
  }
  const auto r = loop.report();
  EXPECT_EQ(r.samples, 50);
  EXPECT_EQ(loop.samples_done(), 50);
  EXPECT_EQ(r.round_trip_us.max, 50.0);
  // Percentiles are the upper edges of 0.1 us bins (capped at the exact max).
  EXPECT_GE(r.round_trip_us.p50, 25.0);
  EXPECT_LE(r.round_trip_us.p50, 25.1 + 1e-9);
  EXPECT_EQ(r.round_trip_us.p99, 50.0);
  EXPECT_LE(r.wake_latency_us.p50, r.wake_latency_us.p99);
  EXPECT_LE(r.wake_latency_us.p99, r.wake_latency_us.max);
  EXPECT_LE(r.exec_us.p50, r.exec_us.max);
  // Bins of 5 us up to 200, trimmed after the last non-empty one (the histogram is drawn to the max).
  ASSERT_GE(r.wake_latency_histogram.size(), 1u);
  ASSERT_LE(r.wake_latency_histogram.size(), 200u);
  EXPECT_GT(r.wake_latency_histogram.back(), 0);
  EXPECT_EQ(r.histogram_bin_us, 5.0);
  EXPECT_EQ(std::accumulate(r.wake_latency_histogram.begin(), r.wake_latency_histogram.end(), std::int64_t{0}), 50);
  EXPECT_TRUE(r.setup_notes.empty()) << r.setup_notes.front();
}

TEST(RealtimeLoop, FaultsAfterNConsecutiveOverrunsOfASlowBody) {
  RealtimeLoop loop(options(1e-3, 3));
  std::atomic<bool> stop{false};
  int calls = 0;
  const auto end = loop.run(
      [&](std::int64_t, std::int64_t deadline, std::int64_t&) {
        ++calls;
        // Each sample's own work takes 1.2 periods, so each ends at least 0.2 ms later than the
        // one before (a preemption only adds to that): a loop that cannot keep dt.
        (void)deadline;
        busy_until(monotonic_ns() + 1'200'000);
        return calls >= 100 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kOverruns);
  EXPECT_EQ(calls, 3);
  EXPECT_EQ(loop.overruns(), 3);
  EXPECT_EQ(loop.report().overruns, 3);
}

TEST(RealtimeLoop, OneStallAndTheCatchUpAfterItDoNotFault) {
  // 10 ms periods; sample 2 stalls for 5 periods. Samples 3.. start at once and finish late too
  // (the schedule does not slip), each about a period less late than the one before: the loop is
  // catching up, which the policy (3 in a row) does not count against it.
  RealtimeLoop loop(options(10e-3, 3));
  std::atomic<bool> stop{false};
  const auto end = loop.run(
      [&](std::int64_t k, std::int64_t deadline, std::int64_t&) {
        if (k == 2) busy_until(deadline + 50'000'000);
        return k == 12 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kDone);
  EXPECT_GE(loop.report().overruns, 5) << "the stalled sample and the ones catching up are overruns";
  EXPECT_EQ(loop.report().samples, 13);
}

TEST(RealtimeLoop, ALoopThatStaysBehindFaultsAfterN) {
  // Each sample's own work takes 1.5 periods: every sample is later than the one before.
  RealtimeLoop loop(options(2e-3, 4));
  std::atomic<bool> stop{false};
  int calls = 0;
  const auto end = loop.run(
      [&](std::int64_t, std::int64_t, std::int64_t&) {
        ++calls;
        busy_until(monotonic_ns() + 3'000'000);
        return calls >= 100 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kOverruns);
  EXPECT_EQ(calls, 4);
}

TEST(RealtimeLoop, OverrunsThatAreNotConsecutiveDoNotFault) {
  // 50 ms periods: the sample after a forced overrun has ~50 ms of slack, so even a loaded
  // machine does not make two overruns in a row (which would fault: the policy under test).
  RealtimeLoop loop(options(50e-3, 2));
  std::atomic<bool> stop{false};
  const auto end = loop.run(
      [&](std::int64_t k, std::int64_t deadline, std::int64_t&) {
        if (k % 3 == 0) busy_until(deadline + 100'000);  // samples 0, 3, 6 overrun
        return k == 6 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kDone);
  EXPECT_EQ(loop.report().overruns, 3);
  EXPECT_EQ(loop.report().samples, 7);
}

TEST(RealtimeLoop, CountAndGoOnPolicyNeverFaults) {
  RealtimeLoop loop(options(1e-3, 0));
  std::atomic<bool> stop{false};
  const auto end = loop.run(
      [&](std::int64_t k, std::int64_t deadline, std::int64_t&) {
        busy_until(deadline + 100'000);
        return k == 19 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_EQ(end, LoopEnd::kDone);
  EXPECT_EQ(loop.report().overruns, 20);
  EXPECT_EQ(loop.report().samples, 20);
}

TEST(RealtimeLoop, StopFlagEndsTheLoopAtTheNextPeriod) {
  RealtimeLoop loop(options(1e-3));
  std::atomic<bool> stop{false};
  std::atomic<std::int64_t> calls{0};
  std::thread stopper([&] {
    while (loop.samples_done() < 5) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    stop.store(true);
  });
  const auto end = loop.run(
      [&](std::int64_t, std::int64_t, std::int64_t&) {
        calls.fetch_add(1);
        return Tick::kContinue;  // never done on its own
      },
      stop);
  stopper.join();
  EXPECT_EQ(end, LoopEnd::kStopped);
  EXPECT_GE(calls.load(), 5);
  EXPECT_EQ(loop.report().samples, calls.load());
  EXPECT_EQ(loop.report().round_trip_us.max, 0.0);  // no round trips reported: zeros, not NaN
}

TEST(RealtimeLoop, AnExceptionFromTheBodyIsRethrownAfterTheJoin) {
  RealtimeLoop loop(options(1e-3));
  std::atomic<bool> stop{false};
  EXPECT_THROW(loop.run(
                   [&](std::int64_t k, std::int64_t, std::int64_t&) -> Tick {
                     if (k == 2) throw std::runtime_error("boom");
                     return Tick::kContinue;
                   },
                   stop),
               std::runtime_error);
  EXPECT_EQ(loop.report().samples, 2);
}

TEST(RealtimeLoop, RefusedPrivilegesFallBackWithOneNoteEach) {
  RealtimeOptions o = options(1e-3);
  o.fifo_priority = 80;
  o.cpu = 4096;  // no such CPU: pinning is always refused
  o.lock_memory = true;
  RealtimeLoop loop(o);
  std::atomic<bool> stop{false};
  const auto end = loop.run([&](std::int64_t k, std::int64_t, std::int64_t&) { return k == 3 ? Tick::kDone : Tick::kContinue; }, stop);
  EXPECT_EQ(end, LoopEnd::kDone);
  const auto notes = loop.report().setup_notes;
  int pin_notes = 0;
  for (const auto& n : notes) pin_notes += n.find("CPU 4096") != std::string::npos;
  EXPECT_EQ(pin_notes, 1);
  EXPECT_LE(notes.size(), 3u);  // at most one per refused request
  EXPECT_EQ(loop.report().samples, 4);
}

// The setup happens in prepare(), on the loop's own thread, before run(): the body then runs on
// that same thread (pinned where prepare() pinned it), and a prepared loop that never runs ends
// cleanly.
TEST(RealtimeLoop, PrepareSetsTheThreadUpBeforeRunAndTheBodyRunsOnIt) {
  RealtimeOptions o = options(1e-3);
  o.cpu = 0;
  RealtimeLoop loop(o);
  loop.prepare();
  loop.prepare();  // idempotent
  std::atomic<bool> stop{false};
  std::vector<int> cpus;
  cpus.reserve(8);
  std::thread::id body_thread;
  loop.run(
      [&](std::int64_t k, std::int64_t, std::int64_t&) {
        body_thread = std::this_thread::get_id();
        cpus.push_back(sched_getcpu());
        return k == 4 ? Tick::kDone : Tick::kContinue;
      },
      stop);
  EXPECT_NE(body_thread, std::this_thread::get_id());
  ASSERT_EQ(cpus.size(), 5u);
  if (loop.report().setup_notes.empty()) {
    for (int c : cpus) EXPECT_EQ(c, 0) << "the body runs on the thread prepare() pinned";
  }
  // A second run prepares a new thread by itself.
  EXPECT_EQ(loop.run([](std::int64_t k, std::int64_t, std::int64_t&) { return k == 1 ? Tick::kDone : Tick::kContinue; }, stop),
            LoopEnd::kDone);
  EXPECT_EQ(loop.report().samples, 2);
}

TEST(RealtimeLoop, APreparedLoopThatNeverRunsIsDestroyedCleanly) {
  for (int i = 0; i < 20; ++i) {
    RealtimeLoop loop(options(1e-3));
    loop.prepare();
  }
}

TEST(RealtimeLoop, PrepareLocksMemoryBeforeRun) {
  RealtimeOptions o = options(1e-3);
  o.lock_memory = true;
  RealtimeLoop loop(o);
  loop.prepare();
  std::ifstream status("/proc/self/status");
  std::string line;
  long locked_kb = -1;
  while (std::getline(status, line))
    if (line.rfind("VmLck:", 0) == 0) locked_kb = std::stol(line.substr(6));
  std::atomic<bool> stop{false};
  loop.run([](std::int64_t, std::int64_t, std::int64_t&) { return Tick::kDone; }, stop);
  const auto notes = loop.report().setup_notes;
  const bool refused = !notes.empty() && notes.front().find("mlockall") != std::string::npos;
  if (refused) GTEST_SKIP() << "mlockall is not permitted here: " << notes.front();
  EXPECT_GT(locked_kb, 0) << "memory is locked once prepare() returns, before any sample";
}

TEST(RealtimeLoop, RejectsBadOptions) {
  EXPECT_THROW(RealtimeLoop(options(0.0)), std::invalid_argument);
  EXPECT_THROW(RealtimeLoop(options(-1e-3)), std::invalid_argument);
  RealtimeOptions o = options(1e-3);
  o.fifo_priority = 100;
  EXPECT_THROW(RealtimeLoop{o}, std::invalid_argument);
}

}  // namespace

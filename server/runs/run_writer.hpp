#pragma once
// RunWriter: every database write of a run, in order, on one writer thread: its events, its
// status changes, and its result (metrics, traces, timing) in one transaction. Runners call it
// from their threads; a run's writes stay in the order they were asked for, and the answers to
// live parameter changes go out from the same thread after the events they caused are stored.
#include <boost/asio/thread_pool.hpp>
#include <cstdint>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "db/run_store.hpp"
#include "runs/live_run.hpp"

namespace pealab::runs {

/// What a run stores when it ends with a result.
struct RunOutcome {
  std::string status;                 ///< completed | diverged | stopped | failed | faulted
  std::optional<std::string> error;   ///< the reason, when not completed
  nlohmann::json timing;              ///< real-time figures (null for fast runs)
  /// Stored instead of the experiment's trace when set (a stage run's pre-/post-roll rows
  /// around the run's): names and columns of equal length.
  std::vector<std::string> channel_names;
  std::vector<std::span<const double>> channels;
};

class RunWriter {
 public:
  RunWriter(db::RunStore& store, std::size_t max_live_events);
  ~RunWriter();  ///< join()

  db::RunStore& store() noexcept { return store_; }

  /// Appends an event to the live list and queues its write.
  void record_event(LiveRun& run, std::optional<double> t, const std::string& kind, nlohmann::json payload);
  /// Ends a run without a result (failed to start, stopped while queued, interrupted): stores
  /// the status (a failure to store is swallowed: the row stays queued/running), then finishes
  /// the live run and refuses its waiting changes. Runs on the calling thread.
  void finish_without_result(LiveRun& run, const std::string& status, const std::optional<std::string>& error);
  /// The same, on the writer thread after every write queued before (waits for it).
  void finish_without_result_in_order(LiveRun& run, const std::string& status, const std::optional<std::string>& error);
  /// Stores the result of a run that ran (metrics, diagnostics, traces, finals, timing) in one
  /// transaction on the writer thread, then finishes the live run. Waits for the write.
  void store_result(LiveRun& run, const Experiment& exp, RunOutcome outcome);
  /// Stores the result of a run from a copy of its first `rows` trace rows (channels of the
  /// experiment's trace, in order), when the runner's own thread cannot (a hung controller
  /// holds it): metrics and diagnostics are computed from the copy. Then finishes the live run.
  void store_snapshot(LiveRun& run, std::vector<std::string> names, std::vector<std::vector<double>> columns,
                      RunOutcome outcome);
  /// Runs `fn` on the writer thread after everything queued so far.
  void post(std::function<void()> fn);
  /// Answers a live change from the writer thread.
  void answer(std::function<void(ParamResult)> done, ParamResult result);

  /// Called on the writer thread after a run's result is stored.
  void set_on_stored(std::function<void(std::int64_t run_id)> hook);
  /// Waits for every queued write (at shutdown).
  void join();

 private:
  void notify_stored(std::int64_t id);
  /// The result's write on the writer thread (waits); false (and the run finished `failed`)
  /// when it could not be stored.
  bool save(LiveRun& run, const db::RunResult& result);

  db::RunStore& store_;
  const std::size_t max_live_events_;
  boost::asio::thread_pool pool_{1};  // FIFO: a run's writes stay in order
  std::mutex mutex_;
  std::function<void(std::int64_t)> on_stored_;
};

}  // namespace pealab::runs

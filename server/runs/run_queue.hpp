#pragma once
// RunQueue: a bounded queue of simulated runs (and of study points) and a fixed pool of worker
// threads, one run per worker, each executed by the SimRunner. A run goes queued -> running ->
// completed | diverged | stopped | failed, and each change is stored. Stops of queued runs and
// live gain changes are validated here; the runner applies them between chunks.
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "runs/live_run.hpp"
#include "runs/run_writer.hpp"
#include "runs/sim_runner.hpp"

namespace pealab::runs {

/// The queue is at its limit (the API answers 503).
class QueueFull : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// What a submission stores with its new row besides the config, in the row's creating
/// transaction (so a crash right after the answer cannot leave the run without them).
struct SubmitNotes {
  std::vector<std::string> warnings;  ///< payloads of warning events (db::NewRun::warnings)
  std::string preset;                 ///< the gain preset the params came from ("": none)
};

/// The row `create_run` stores for a config, with its notes.
db::NewRun run_row(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes = {});

/// One run of a suite: its config, a JSON descriptor stored with the suite, and what to compute
/// from the finished experiment (stored as the run's finals).
struct BatchJob {
  ExperimentConfig config;
  nlohmann::json descriptor;
  Summarizer summarize;
};

/// How a stop request went (shared by both runners).
enum class StopOutcome { kNotFound, kAlreadyEnded, kStopping, kStopped };

/// Validates {"name": value, ...} against the run's controller schema and the core's check
/// (check_controller_params on the current values with the change applied), then queues it for
/// the run's runner; `done` is called once with the outcome (maybe later, from the runner).
void request_params(LiveRun& run, const nlohmann::json& params, std::function<void(ParamResult)> done);

class RunQueue {
 public:
  struct Options {
    int workers = 2;              ///< runs executing at once
    std::size_t max_queue = 256;  ///< queued runs beyond which submit() throws QueueFull
  };
  RunQueue(RunWriter& writer, SimRunner& runner, Options options);
  ~RunQueue();  ///< shutdown("server stopped") if still running
  RunQueue(const RunQueue&) = delete;
  RunQueue& operator=(const RunQueue&) = delete;

  /// Starts the workers.
  void start();

  /// Stores the run as queued and enqueues it; returns its id. Throws QueueFull.
  std::int64_t submit(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes = {});
  /// Stores a suite and all its runs (one transaction) and enqueues them, all or none.
  std::pair<std::int64_t, std::vector<std::int64_t>> submit_suite(const std::string& kind, const std::string& gains,
                                                                  const std::vector<BatchJob>& jobs);
  /// A queued run ends `stopped` at once; a running one at its next chunk boundary
  /// (kStopping). kNotFound: not in this queue.
  StopOutcome stop(std::int64_t id, const std::string& reason);

  /// The in-memory state of a queued or running run (nullptr once it is stored and done).
  std::shared_ptr<LiveRun> find(std::int64_t id) const;
  std::size_t queued() const;
  std::size_t running() const;
  /// The ids of the runs queued or running, in id order.
  std::vector<std::int64_t> active_ids() const;

  /// Studies: runs `task` on a worker between runs (stored runs go first). False when stopping.
  bool post_task(std::function<void()> task);
  bool stopping() const;

  /// SIGTERM: no new runs; queued runs become `interrupted` (reason); running runs stop at their
  /// next chunk and are stored as `stopped`. Waits for the workers up to `grace`; a worker still
  /// busy then (its controller does not return) is left behind: its run is stored `failed`
  /// saying so. Returns how many workers were left behind.
  int shutdown(const std::string& reason, std::chrono::milliseconds grace = std::chrono::seconds(3));

 private:
  void worker_loop(std::size_t index);
  void enqueue_locked(std::shared_ptr<LiveRun> run);

  RunWriter& writer_;
  SimRunner& runner_;
  const Options options_;

  mutable std::mutex mutex_;
  std::condition_variable cv_, idle_cv_;
  std::deque<std::shared_ptr<LiveRun>> queue_;
  std::deque<std::function<void()>> tasks_;  // study points (see post_task)
  std::map<std::int64_t, std::shared_ptr<LiveRun>> active_;  // queued and running
  std::size_t reserved_ = 0;  // queue slots taken by submits still writing their row
  std::size_t running_ = 0;
  bool stopping_ = false;
  struct Worker {
    std::thread thread;
    bool done = false;                 // under mutex_
    std::shared_ptr<LiveRun> current;  // the run it executes, under mutex_
  };
  std::vector<std::unique_ptr<Worker>> workers_;
};

}  // namespace pealab::runs

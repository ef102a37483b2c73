#pragma once
// RunManager: what the API and the studies see of runs, in one place: simulated runs go to the
// run queue (RunQueue: queue, workers, stop, live gains; each run executed by the SimRunner),
// runs on a hardware stage to the StageRunner (one thread and supervisor per run, the stage's
// link and gate, the latched e-stop); every database write of a run goes through one RunWriter.
// This class only routes between them.
#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "db/run_store.hpp"
#include "runs/live_run.hpp"
#include "runs/run_queue.hpp"
#include "runs/run_writer.hpp"
#include "runs/sim_runner.hpp"
#include "runs/stage_runner.hpp"
#include "stages/stage_registry.hpp"

namespace pealab::runs {

class RunManager {
 public:
  struct Options {
    int workers = 2;               ///< runs executing at once
    std::size_t max_queue = 256;   ///< queued runs beyond which submit() throws QueueFull
    std::size_t fast_chunk = 4096; ///< steps per chunk of a fast run (granularity of stop/tuning)
    double realtime_chunk_s = 1.0 / 30.0;  ///< wall time per chunk of a realtime run
    std::size_t max_live_events = 1000;    ///< param/warning events kept in memory per run
  };
  using StopOutcome = runs::StopOutcome;

  RunManager(db::RunStore& store, Options options);
  /// Stage runs: the admin's stages (may be null) and the real-time thread setup. Call before start().
  void attach_stages(stages::StageRegistry* registry, RealtimeSetup setup);
  stages::StageRegistry* stages() const noexcept { return stages_->registry(); }
  ~RunManager();  ///< shutdown("server stopped") if still running
  RunManager(const RunManager&) = delete;
  RunManager& operator=(const RunManager&) = delete;

  /// Recovery, then the workers: runs a previous process left queued or running are marked
  /// `interrupted` (with `reason`). Returns how many were marked.
  int start(const std::string& reason);

  /// Stores the run as queued and enqueues it; returns its id. Throws QueueFull. A run on a stage
  /// (backend.type "stage") is not queued: it claims its stage (StageUnavailable when another
  /// run holds it, or it is e-stopped or held) and starts at once on its own real-time thread.
  /// `notes`: the warning events and the gain preset stored with the new row.
  std::int64_t submit(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes = {});
  /// Stores a suite and all its runs (one transaction) and enqueues them, all or none.
  std::pair<std::int64_t, std::vector<std::int64_t>> submit_suite(const std::string& kind, const std::string& gains,
                                                                  const std::vector<BatchJob>& jobs);

  /// A queued run ends `stopped` at once; a running one at its next chunk boundary (kStopping).
  StopOutcome stop(std::int64_t id, const std::string& reason = "requested");
  /// stop(), then waits up to `wait` for the run's runner to acknowledge: `confirmed` is false
  /// when it did not (a controller that does not return).
  struct StopAnswer {
    StopOutcome outcome;
    bool confirmed;
  };
  StopAnswer stop_and_wait(std::int64_t id, std::chrono::milliseconds wait, const std::string& reason = "requested");

  /// Live tuning: validates {"name": value, ...} against the run's controller schema and hands
  /// it to the runner after the core's check; `done` is called once (maybe from the runner's
  /// side, so it must only post) with the outcome (server/api maps it to a status and JSON).
  void set_params(std::int64_t id, const nlohmann::json& params, std::function<void(ParamResult)> done);

  /// The in-memory state of a queued or running run (nullptr once it is stored and done).
  std::shared_ptr<LiveRun> find(std::int64_t id) const;

  struct Counts {
    std::size_t queued = 0, running = 0;
  };
  Counts counts() const;
  /// The runs queued or running: {id, stage}, stage runs first, then simulated ones (stage ""),
  /// each in id order.
  std::vector<std::pair<std::int64_t, std::string>> active_runs() const;

  /// SIGTERM: no new runs; queued runs become `interrupted` (reason); running runs stop at their
  /// next chunk or sample and are stored. Returns when every runner has finished, or after a
  /// grace of 3 s in all: a thread whose controller does not return is left behind (its run is
  /// stored saying so; a stage's supervisor has taken the stage safe). Returns how many were
  /// left behind: the process must then exit without running destructors (std::_Exit).
  int shutdown(const std::string& reason);

  db::RunStore& store() noexcept { return writer_.store(); }

  /// Called on the writer thread after a run's result is stored (e.g. to evaluate and cache a
  /// suite when its last run finished).
  void set_on_stored(std::function<void(std::int64_t run_id)> hook);
  /// POST /api/estop: latches every stage; their runs fault ("emergency stop") and ramp to
  /// safe_u; idle stages get safe_u over their link (StageRunner::estop).
  nlohmann::json estop(const std::string& source);
  /// A reload of the stages file (StageRunner::reload: ReloadRefused while a stage is in use).
  stages::StageDiff reload_stages(std::vector<stages::StageConfig> next) { return stages_->reload(std::move(next)); }
  /// POST /api/estop/reset (StageRunner::reset_estop).
  std::pair<nlohmann::json, bool> reset_estop(const std::string& stage);

  /// Studies: runs `task` on a worker between runs (stored runs go first). Tasks are short (one
  /// metrics-only study point each); ones still queued at shutdown are dropped, their owner marks
  /// its study interrupted. False when the server is shutting down.
  bool post_task(std::function<void()> task);
  /// True once shutdown() has begun: long tasks (a tuning job) check it and end early.
  bool stopping() const;

 private:
  RunWriter writer_;
  SimRunner sim_;
  RunQueue queue_;
  std::unique_ptr<StageRunner> stages_;
  bool shut_down_ = false;
  int left_behind_ = 0;
};

}  // namespace pealab::runs

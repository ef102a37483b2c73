#pragma once
// Tuning jobs posted to POST /api/tune: `pealab tune`'s search (suite::tune_controller, the same
// objective, method and result for the same controller, budget, seed and target) run by the
// server as a job. A job is one task on the RunManager's worker pool (one worker, its runs on
// that worker's thread: never an I/O thread, never a thread of its own); at most
// `max_running` run at once and up to `max_jobs` are queued or running (409 beyond). Progress
// (evaluations, best objective, convergence history) is kept in memory while it runs and written
// to tune_jobs (migration 0009) every second and at the end; the result is saved as a named gain
// preset (RunStore presets, offered by the New-experiment form). Stop ends the search after the
// current batch and saves the best so far; a server shutdown ends it `interrupted` (no preset),
// and a job a previous server left queued or running is marked `interrupted` at start.
#include <chrono>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <string>
#include <utility>
#include <vector>

#include "experiment/tuning.hpp"

#include "db/run_store.hpp"
#include "db/tune_store.hpp"
#include "runs/run_manager.hpp"
#include "runs/task_lifeline.hpp"

namespace pealab::studies {

/// A tuning job's request, validated by the API (api/tune_routes.cpp).
struct TuneRequest {
  std::string controller;
  int budget = 0;
  std::uint64_t seed = 1;
  std::vector<std::string> scenarios;  ///< paper scenario ids, never empty
  std::string stage = "nominal";       ///< stage variant id
  std::string preset;                  ///< gain preset name the result is saved as
  double max_ms_db = kDefaultMaxMsDb;  ///< dB; +inf: no limit (tuning.hpp)
  double step_emax_weight = 0.0;       ///< the objective's weight of the step's e_max
  std::vector<std::pair<std::string, double>> fixed;  ///< parameters held out of the search
  /// The search target these describe.
  TuningTarget target() const { return {scenarios, stage, fixed, max_ms_db, step_emax_weight}; }
};

/// More jobs than `max_jobs` queued or running (the API answers 409).
class TuneJobsFull : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

class TuneManager {
 public:
  struct Options {
    std::size_t max_running = 1;  ///< jobs searching at once (each holds one run worker)
    std::size_t max_jobs = 4;     ///< queued + running; beyond, submit() throws TuneJobsFull
  };
  /// `db_path` is the file `store` opened; jobs left queued/running by a previous server are
  /// marked interrupted here.
  TuneManager(db::RunStore& store, runs::RunManager& runs, const std::string& db_path, Options options);
  ~TuneManager();  ///< jobs still queued or running become `interrupted`

  /// Stores the job (queued) and starts it when a slot is free; returns its id. Throws
  /// TuneJobsFull, or runs::QueueFull when the server is stopping.
  std::int64_t submit(const TuneRequest& request);

  enum class StopOutcome { kNotFound, kAlreadyEnded, kCancelled, kStopping };
  /// A queued job is cancelled at once (kCancelled, nothing evaluated, no preset); a running one
  /// stops after its current batch and saves the best so far (kStopping).
  StopOutcome stop(std::int64_t id);

  /// api.md "Tuning jobs": the job with status, progress, history, params, preset; null if none.
  nlohmann::json get(std::int64_t id);
  /// The jobs without their history, newest first.
  nlohmann::json list();

  const Options& options() const noexcept { return options_; }

  struct Active;

 private:
  void start_next_locked();
  void run_job(const std::shared_ptr<Active>& a);

  runs::TaskLifeline life_;

  db::RunStore& store_;
  runs::RunManager& runs_;
  std::shared_ptr<db::TuneStore> jobs_;
  Options options_;
  std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<Active>> active_;  // queued and running
  std::deque<std::int64_t> pending_;                        // queued, in order
  std::size_t running_ = 0;
};

}  // namespace pealab::studies

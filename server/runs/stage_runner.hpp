#pragma once
// StageRunner: runs on the admin's hardware stages. A stage run is not queued: it claims its
// stage (one run per stage) and starts at once on a thread of its own (a StageSession: set-up,
// the real-time loop, its supervisor, the post-roll, the stored result).
//
// Per stage it keeps one link (the stage's StageIo, opened once and kept) and one gate (a
// mutex). Everything that decides what the stage does next takes the gate: creating a run,
// the e-stop, its reset. So an e-stop and a run creation never interleave: a run created before
// the e-stop took the gate is faulted by it and listed in its answer; one asked for after it is
// refused (the latch). An idle stage is commanded safe over the same link a run uses, under the
// gate, so never while a run drives it.
//
// The latch (POST /api/estop) is stored (StageEstopStore) before the answer and loaded at start:
// a latched stage refuses runs (StageUnavailable, 409) until POST /api/estop/reset releases it,
// which is itself refused while the far side still reports a fault.
#include <atomic>
#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "db/stage_estop_store.hpp"
#include "runs/live_run.hpp"
#include "runs/run_queue.hpp"
#include "runs/run_writer.hpp"
#include "stages/stage_registry.hpp"

namespace pealab::runs {

/// A run asked for a stage that cannot take it now (the API answers 409 naming the stage).
class StageUnavailable : public std::runtime_error {
 public:
  StageUnavailable(std::string stage, std::int64_t run_id, const std::string& message)
      : std::runtime_error(message), stage_(std::move(stage)), run_id_(run_id) {}
  const std::string& stage() const noexcept { return stage_; }
  /// The run holding the stage, 0 when none does (latched, held).
  std::int64_t run_id() const noexcept { return run_id_; }

 private:
  std::string stage_;
  std::int64_t run_id_;
};

/// Another run holds the stage.
class StageBusyError : public StageUnavailable {
 public:
  StageBusyError(std::string stage, std::int64_t run_id)
      : StageUnavailable(stage, run_id,
                         "stage '" + stage + "' is busy: run " + std::to_string(run_id) +
                             " holds it (one run at a time per stage; stop it or wait)") {}
};

/// A reload refused because a stage is in use; what() names the run and the stage.
class ReloadRefused : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// How stage runs' real-time threads are set up (`pealab serve --rt-priority/--rt-cpu/--no-mlock`).
struct RealtimeSetup {
  int priority = 0;         ///< SCHED_FIFO priority 1..99; 0 = normal scheduling
  int cpu = -1;             ///< CPU to pin to; -1 = none
  bool lock_memory = true;  ///< mlockall for the run
};

class StageSession;

class StageRunner {
 public:
  /// `registry` may be null (no stages file): every stage run is refused as unknown. The latch
  /// store is opened on the writer's database.
  StageRunner(RunWriter& writer, stages::StageRegistry* registry, RealtimeSetup setup);
  ~StageRunner();  ///< shutdown("server stopped") if still running
  StageRunner(const StageRunner&) = delete;
  StageRunner& operator=(const StageRunner&) = delete;

  stages::StageRegistry* registry() const noexcept { return registry_; }

  /// Claims the stage and starts the run on its own thread; returns its id. Throws
  /// std::invalid_argument (unknown stage), json::ConfigError("dt", below the stage's min_dt),
  /// StageUnavailable (busy, e-stopped, held), QueueFull (shutting down).
  std::int64_t submit(const ExperimentConfig& cfg, SubmitNotes notes = {});
  /// A running stage run stops at its next sample and ramps (kStopping).
  StopOutcome stop(std::int64_t id, const std::string& reason);
  std::shared_ptr<LiveRun> find(std::int64_t id) const;
  std::size_t running() const;
  /// The active stage runs: {id, stage}, in id order.
  std::vector<std::pair<std::int64_t, std::string>> active() const;

  /// POST /api/estop: latches every stage (stored first); its run faults ("emergency stop") at
  /// its next sample and ramps to safe_u; an idle stage gets safe_u over its link. Waits up to
  /// `ack` for each run's loop to acknowledge. Returns {source, at, stages: [{stage, run_id,
  /// action, latched, confirmed}]}; also kept in the registry's list.
  nlohmann::json estop(const std::string& source, std::chrono::milliseconds ack = std::chrono::milliseconds(500));
  /// POST /api/estop/reset: releases the latch of `stage` (all latched stages when empty) when
  /// its far side confirms safe_u and reports no fault. Returns {stages: [{stage, released,
  /// reason}]} and whether every stage asked for was released (or was not latched).
  std::pair<nlohmann::json, bool> reset_estop(const std::string& stage);

  /// A reload of the stages file (POST /api/admin/reload, SIGHUP): takes every stage's gate (no
  /// run can be created, no e-stop or reset is half done meanwhile), refuses with ReloadRefused
  /// while a stage run is active, its thread is still ending, or a stage is held, else replaces
  /// the registry's set (StageRegistry::replace). A changed or removed stage's link is closed
  /// (the next use opens the new address); an added stage gets its stored e-stop latch back.
  stages::StageDiff reload(std::vector<stages::StageConfig> next);

  /// SIGTERM, first half: no new runs; every stage run is asked to stop (it ramps and is stored).
  void begin_shutdown(const std::string& reason);
  /// Second half: waits for the runs until `deadline`; a run whose thread is still busy then (a
  /// controller that does not return: its supervisor has faulted it and taken the stage safe) is
  /// left behind. Returns how many threads were left behind.
  int finish_shutdown(std::chrono::steady_clock::time_point deadline);
  /// Both halves, with a grace of 3 s.
  int shutdown(const std::string& reason);

 private:
  friend class StageSession;  // reports back: done(), hold(), link()
  struct Slot {
    std::mutex gate;                      // creation, e-stop, reset, idle commands
    std::unique_ptr<stages::StageIo> link;  // opened on first use, kept for the server's life
  };
  struct Thread {
    std::shared_ptr<LiveRun> run;
    std::shared_ptr<StageSession> session;
    std::thread thread;
    std::shared_ptr<std::atomic<bool>> done;
  };
  Slot& slot(const std::string& stage);
  /// The stage's link, opened (under its gate). Throws std::runtime_error naming it.
  stages::StageIo& link(const std::string& stage);
  /// A session's run has ended and its stage may take the next run.
  void finished(const std::shared_ptr<LiveRun>& run);
  void latch(const std::string& stage, const std::string& reason, const std::string& source, const std::string& at);
  void reap_locked();

  RunWriter& writer_;
  stages::StageRegistry* registry_;
  const RealtimeSetup setup_;
  std::unique_ptr<db::StageEstopStore> latches_;
  // One per stage configured at start or added by a reload; never erased (a Slot& stays valid).
  // slots_mutex_ guards the map itself, briefly (never held while waiting for a gate).
  mutable std::mutex slots_mutex_;
  std::map<std::string, std::unique_ptr<Slot>> slots_;

  mutable std::mutex mutex_;
  std::map<std::int64_t, std::shared_ptr<LiveRun>> active_;
  std::vector<Thread> threads_;
  bool stopping_ = false;
  std::string stop_reason_;
};

}  // namespace pealab::runs

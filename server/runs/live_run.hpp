#pragma once
// LiveRun: what a queued or running run shares between its runner (the only writer: a worker of
// the run queue, or a stage run's thread and its supervisor) and any number of readers (HTTP
// handlers, WebSocket sessions). The runner never waits for a reader:
//  - samples live in the Experiment's preallocated TraceRecorder; after each chunk the runner
//    publishes how many rows are complete (`published`, release). Rows below that index are never
//    written again, so readers copy them without a lock (acquire) through `columns()`;
//  - everything else a reader needs (status, final result, events, current gains) sits behind a
//    small mutex that the runner takes only between chunks, never inside a step.
// Readers use the first half of the methods; the runner-side ones are marked "Runner:".
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "experiment/experiment.hpp"
#include "experiment/experiment_config.hpp"

namespace pealab::runs {

enum class Pace { kFast, kRealtime };
inline const char* to_string(Pace p) noexcept { return p == Pace::kFast ? "fast" : "realtime"; }

/// Outcome of a live parameter change, for PATCH and the WebSocket `set` (server/api turns it
/// into a status code and JSON).
struct ParamResult {
  enum class Outcome {
    kApplied,     ///< applied at `t`: `applied` holds the new values
    kInvalid,     ///< rejected by the controller's check: `field` (may be empty) and `message`
    kNotFound,    ///< no such run
    kNotRunning,  ///< queued or ended (also: ended before the change was applied)
    kBusy,        ///< too many changes waiting for the next chunk
  };
  Outcome outcome = Outcome::kApplied;
  std::string field;       ///< the parameter at fault (kInvalid)
  std::string message;     ///< why, for every outcome but kApplied
  nlohmann::json applied;  ///< {"name": value, ...} (kApplied)
  double t = 0.0;          ///< run time of the first sample computed with the new values (kApplied)
};

/// A refusal of a parameter change.
ParamResult refused(ParamResult::Outcome o, std::string message, std::string field = {});

/// One change waiting for the runner: parameter indices and values, already validated.
struct PendingChange {
  std::vector<std::pair<std::size_t, double>> values;
  std::function<void(ParamResult)> done;  ///< called once, from the runner's side: must only post
};

/// An event as the live view shows it (also stored in the database).
struct LiveEvent {
  std::optional<double> t;
  std::string kind;
  nlohmann::json payload;
};

/// Named scalars computed from the finished experiment (stored as the run's `finals`).
using Summarizer = std::function<nlohmann::json(const Experiment&)>;

/// Life of a run in memory.
enum class LiveState { kQueued, kRunning, kDone };

/// {"name": value} of a controller's current parameters.
nlohmann::json params_json(const Controller& c);

class LiveRun {
 public:
  LiveRun(std::int64_t id, ExperimentConfig cfg, Pace pace, Summarizer summarize = {});

  std::int64_t id() const noexcept { return id_; }
  Pace pace() const noexcept { return pace_; }
  const ExperimentConfig& config() const noexcept { return cfg_; }

  LiveState state() const noexcept { return state_.load(std::memory_order_acquire); }
  /// Rows of the trace that are complete and safe to read (0 until running).
  std::int64_t published() const noexcept { return published_.load(std::memory_order_acquire); }
  std::int64_t total_steps() const noexcept { return cfg_.total_steps(); }
  double dt() const noexcept { return cfg_.dt; }
  /// Run time (s) of sample i.
  double time_of(std::int64_t i) const noexcept {
    return static_cast<double>(i - cfg_.settle_steps()) * cfg_.dt;
  }

  /// Channel names (valid once running; fixed for the run).
  const std::vector<std::string>& channel_names() const noexcept { return names_; }
  /// Base pointers of each channel's samples (valid once running; read below `published()`).
  const std::vector<const double*>& columns() const noexcept { return columns_; }

  /// Status text as the API spells it ("queued", "running", or the final status).
  std::string status() const;
  /// The writer is about to store `status` as the run's final one (readers of the store may see
  /// it before finish() runs): from now on the run has ended as far as a stop is concerned.
  void mark_ending(const std::string& status);
  /// The final status once it is being stored or stored; "" while the run goes on.
  std::string ended_as() const;
  /// Copies events from index `from` on; returns the total count.
  std::size_t events_since(std::size_t from, std::vector<LiveEvent>& out) const;
  /// Current controller gains {"name": value}.
  nlohmann::json params() const;
  /// The final message's content, once the run is done and stored.
  struct Final {
    std::string status;
    nlohmann::json metrics;  // null unless the run got to run
    std::optional<std::string> error;
    nlohmann::json timing;   // realtime pacing figures (null for fast runs)
  };
  std::optional<Final> final_result() const;
  /// The admin-configured stage this run drives ("" on the simulator).
  const std::string& stage() const noexcept { return cfg_.backend.stage; }
  bool on_stage() const noexcept { return cfg_.backend.type == "stage"; }
  /// Live real-time figures of a stage run (null until its loop runs), refreshed ~4 times a second.
  nlohmann::json live_timing() const;

  /// E-stop: the run's real-time loop faults it ("emergency stop") at its next sample and ramps.
  void request_estop() noexcept { estop_.store(true, std::memory_order_release); }
  bool estop_requested() const noexcept { return estop_.load(std::memory_order_acquire); }
  /// Asks the runner to stop at its next chunk boundary (or sample, on a stage), with a reason.
  void request_stop(const std::string& reason);
  bool stop_requested() const noexcept { return stop_requested_.load(std::memory_order_acquire); }
  std::string stop_reason() const;

  /// The runner saw the stop or e-stop request and acted on it (or the run ended).
  bool acknowledged() const noexcept { return acked_.load(std::memory_order_acquire); }
  /// Waits up to `timeout` for acknowledged(); true when it came.
  bool wait_acknowledged(std::chrono::milliseconds timeout) const;

  /// Changes that may wait for the next chunk; beyond, a change is refused (429).
  static constexpr std::size_t kMaxPending = 64;
  enum class Enqueued { kOk, kNotRunning, kBusy };
  /// Queues a validated change for the runner (`done` is called later only when kOk).
  Enqueued enqueue_change(PendingChange change);

  // --- Runner side ---------------------------------------------------------------------------
  /// Runner: the experiment it built (kept alive while readers hold this run); fixes the channels.
  void attach(std::unique_ptr<Experiment> experiment);
  Experiment* experiment() noexcept { return experiment_.get(); }
  const Summarizer& summarizer() const noexcept { return summarize_; }
  /// Runner: live first, then stored: status "running" with the controller's gains.
  void set_running(nlohmann::json params);
  /// Runner: rows [0, n) are complete.
  void publish(std::int64_t n) noexcept { published_.store(n, std::memory_order_release); }
  /// Runner: the change requests waiting (all; or none when `try_only` and the lock is contended).
  std::vector<PendingChange> take_pending(bool try_only);
  /// Runner: the oldest waiting change, if any.
  std::optional<PendingChange> pop_pending();
  /// Runner: replaces / merges the gains readers see.
  void set_params(nlohmann::json params);
  void merge_params(const nlohmann::json& applied);
  /// Runner: appends an event to the live list (kept when below `cap`, or a status/stop/estop).
  void add_event(LiveEvent event, std::size_t cap);
  /// Runner: publishes the latest live timing snapshot.
  void set_live_timing(nlohmann::json timing);
  /// Runner: the stop or e-stop was seen (wakes wait_acknowledged).
  void acknowledge() noexcept;
  /// Runner: the run is over: its final result; returns the changes still waiting (to refuse).
  std::vector<PendingChange> finish(Final final);

 private:
  const std::int64_t id_;
  const Pace pace_;
  const ExperimentConfig cfg_;
  const Summarizer summarize_;

  std::atomic<LiveState> state_{LiveState::kQueued};
  std::atomic<std::int64_t> published_{0};
  std::atomic<bool> stop_requested_{false};
  std::atomic<bool> estop_{false};
  std::atomic<bool> acked_{false};
  std::unique_ptr<Experiment> experiment_;
  std::vector<std::string> names_;
  std::vector<const double*> columns_;

  mutable std::mutex mutex_;
  mutable std::condition_variable ack_cv_;
  std::string status_ = "queued";
  std::string ending_status_;  // mark_ending(): stored, or being stored, before finish()
  std::string stop_reason_ = "requested";
  std::vector<LiveEvent> events_;
  nlohmann::json params_ = nlohmann::json::object();
  std::vector<PendingChange> pending_;
  std::optional<Final> final_;
  nlohmann::json live_timing_;  // stage runs: the supervisor's latest snapshot
};

}  // namespace pealab::runs

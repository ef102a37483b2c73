#pragma once
// One experiment: Backend + Controller + Reference + Disturbances, stepped at dt. The loop is
// allocation-free; storage is the preallocated TraceRecorder. No threads, clocks or I/O here:
// the caller (CLI or server RunManager) decides pacing, stop requests and live tuning between
// calls to advance().
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "backend/backend.hpp"
#include "control/controller.hpp"
#include "experiment/experiment_config.hpp"
#include "experiment/metrics.hpp"
#include "experiment/probe.hpp"
#include "experiment/run_diagnostics.hpp"
#include "experiment/trace_recorder.hpp"
#include "signal/reference.hpp"

namespace pealab {

enum class RunStatus { kRunning, kCompleted, kDiverged, kStopped, kFaulted };

/// "running", "completed", "diverged", "stopped", "faulted".
const char* to_string(RunStatus s) noexcept;

/// What a run keeps. kTrace: every sample of every channel (stored runs, `pealab run`; metrics
/// and diagnostics are computed from the trace). kMetricsOnly: no trace; the metrics and
/// diagnostics over the configured window are accumulated in the step loop by the same
/// accumulators, so they equal the traced run's bit for bit (study points, issue 11).
enum class Recording { kTrace, kMetricsOnly };

class Experiment {
 public:
  /// Builds everything and allocates the traces (none for kMetricsOnly). Throws
  /// std::invalid_argument for an unknown controller or backend type (the JSON edge rejects those
  /// first, with a field path).
  explicit Experiment(const ExperimentConfig& cfg, Recording recording = Recording::kTrace);
  /// Same, over a backend the caller built (a hardware stage): `cfg.backend` then only supplies
  /// the plant parameters used for the initial hold voltage (plant-and-paper.md §3).
  Experiment(const ExperimentConfig& cfg, std::unique_ptr<Backend> backend, Recording recording = Recording::kTrace);

  /// Real-time: runs up to `max_steps` more samples; returns the status afterwards.
  RunStatus advance(std::int64_t max_steps) noexcept;
  /// Runs to the end (or until divergence).
  RunStatus run() noexcept { return advance(total_steps_); }
  /// Ends the run as `stopped` (the samples so far are kept).
  void stop() noexcept {
    if (status_ == RunStatus::kRunning) status_ = RunStatus::kStopped;
  }

  RunStatus status() const noexcept { return status_; }
  /// Ends the run as `faulted` with a static reason (e.g. "emergency stop"); the samples so far
  /// are kept.
  void fault(const char* why) noexcept {
    if (status_ == RunStatus::kRunning) {
      status_ = RunStatus::kFaulted;
      reason_ = why;
    }
  }
  /// Why the run diverged or faulted (a static string; empty otherwise).
  const char* divergence_reason() const noexcept { return reason_; }
  std::int64_t steps_done() const noexcept { return done_; }
  std::int64_t total_steps() const noexcept { return total_steps_; }
  /// Time (s) of the next sample to run.
  double time() const noexcept { return static_cast<double>(done_ - settle_steps_) * cfg_.dt; }

  Controller& controller() noexcept { return *controller_; }
  const Controller& controller() const noexcept { return *controller_; }
  Backend& backend() noexcept { return *backend_; }
  /// The recorded samples (empty for kMetricsOnly).
  const TraceRecorder& trace() const noexcept { return trace_; }
  const ExperimentConfig& config() const noexcept { return cfg_; }
  Recording recording() const noexcept { return recording_; }

  /// Metrics over the configured window: from the trace, or accumulated on line (kMetricsOnly).
  Metrics metrics() const;
  /// Diagnostics over the configured window, from the trace or accumulated on line.
  RunDiagnostics diagnostics() const;
  /// Metrics over any window [from, to), from the trace (no samples for kMetricsOnly).
  Metrics metrics(double from, double to) const;
  /// The loop measured by the run's probe over the metrics window (S, T, PS/KS, margins), from
  /// the trace or, for kMetricsOnly, from the window's samples the probe kept; nullopt without a
  /// probe. Throws std::invalid_argument when the window is too short for the analysis.
  std::optional<ProbeAnalysis> loop_response() const;

  /// Fixed channels recorded before the controller's internals.
  static constexpr std::size_t kFixedChannels = 7;  // t, xd, x, x_true, u, e, d
  /// The channel of the probe (after the controller's signals, only when there is a probe).
  static constexpr const char* kProbeChannel = "exc";

 private:
  bool diverge(const char* why) noexcept;
  template <bool kRecordTrace>
  RunStatus advance_impl(std::int64_t max_steps) noexcept;

  ExperimentConfig cfg_;
  Recording recording_;
  std::unique_ptr<Backend> backend_;
  std::unique_ptr<Controller> controller_;
  Reference reference_;
  TraceRecorder trace_;
  std::vector<double*> columns_;  // trace storage of each channel, resolved once
  struct StepDisturbance {
    std::int64_t first_sample;  // sample index k (t_k = k dt) from which it acts
    double amplitude;
  };
  std::vector<StepDisturbance> disturbances_;
  std::optional<Probe> probe_;           // the loop probe, when the config has one
  double* exc_col_ = nullptr;            // its trace column
  MetricsAccumulator metrics_acc_;       // kMetricsOnly: fed in the step loop
  DiagnosticsAccumulator diagnostics_acc_;
  std::int64_t settle_steps_, total_steps_;
  std::int64_t done_ = 0;
  RunStatus status_ = RunStatus::kRunning;
  const char* reason_ = "";  // static literals only: setting it must not allocate
};

}  // namespace pealab

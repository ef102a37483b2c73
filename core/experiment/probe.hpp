#pragma once
// A run's loop probe (ExperimentConfig::excitation): what the step loop injects and records, and
// the analysis of the recorded probe into S, T, PS/KS and margins (signal/loop_response), used
// by the Experiment (tuning's Ms per candidate) and by GET /api/runs/{id}/loop on a stored trace.
//
// Injection: at u the probe is added to the command before the DAC, at y to the measurement the
// controller sees (the recorded x stays the sensor's reading). Channel `exc` holds the probe
// present at the injection point at each sample, so with u the applied voltage (probe included)
// S = U/EXC exactly. On a simulated stage with a command delay of n samples the probe is fed n
// samples ahead (the loop does not know it; only what reaches the stage matters), so the probe in
// the applied u at sample k is exc_k: the same as injecting it after the delay.
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "experiment/experiment_config.hpp"
#include "signal/excitation.hpp"
#include "signal/loop_response.hpp"

namespace pealab {

/// The window a loop answer used.
struct ProbeWindow {
  double from = 0.0, to = 0.0;  ///< s, [from, to)
  std::size_t samples = 0;      ///< analysed (whole periods for a periodic probe)
  std::size_t periods = 0;      ///< 0 for a Welch analysis
};

/// The measured loop of a run with its window.
struct ProbeAnalysis {
  LoopResponse loop;
  ProbeWindow window;
};

/// Analyses a run's probe from its channels (t, exc, u, x: the same length) over [from, to): a
/// periodic multisine probe over the whole periods from the first sample of the window, any other
/// probe with Welch (segment 0 = automatic). Throws std::invalid_argument when the config has no
/// probe or the window is too short (the message says how many samples it holds).
ProbeAnalysis analyse_probe(const ExperimentConfig& cfg, std::span<const double> t, std::span<const double> exc,
                            std::span<const double> u, std::span<const double> x, double from, double to,
                            std::size_t segment = 0, double f_max = 1e300);

/// What the step loop of an Experiment does with a probe: the values to inject and record, and,
/// for a run without a trace, the samples of the metrics window kept for the analysis (sized once;
/// add() is allocation-free).
class Probe {
 public:
  /// `lead`: samples of command delay the probe at u is fed ahead by (0 for y, or on hardware).
  /// `keep`: samples to keep for analysis (0 when the run records a trace).
  Probe(const ExperimentConfig& cfg, int lead, std::size_t keep);
  /// The probe present at the injection point at sample k (channel `exc`).
  double at(std::int64_t k) const noexcept { return exc_.at_sample(k); }
  /// What to add to the command at sample k (at u: the probe of sample k + lead).
  double command_offset(std::int64_t k) const noexcept { return exc_.at_sample(k + lead_); }
  bool at_u() const noexcept { return cfg_.excitation.at == ExcitationConfig::At::kU; }
  bool at_y() const noexcept { return cfg_.excitation.at == ExcitationConfig::At::kY; }
  /// Keeps a sample (time t, probe, applied u, measured x) when it falls in the metrics window.
  void add(double t, double exc, double u, double x) noexcept {
    if (t < cfg_.metrics.from || t >= cfg_.metrics.to || n_ >= t_.size()) return;
    t_[n_] = t, e_[n_] = exc, u_[n_] = u, x_[n_] = x;
    ++n_;
  }
  /// The analysis of the kept samples (a run without a trace).
  ProbeAnalysis analyse() const;

 private:
  ExperimentConfig cfg_;
  Excitation exc_;
  std::int64_t lead_;
  std::vector<double> t_, e_, u_, x_;
  std::size_t n_ = 0;
};

}  // namespace pealab

#include "experiment/experiment.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "backend/simulated_stage.hpp"

namespace pealab {

const char* to_string(RunStatus s) noexcept {
  switch (s) {
    case RunStatus::kRunning: return "running";
    case RunStatus::kCompleted: return "completed";
    case RunStatus::kDiverged: return "diverged";
    case RunStatus::kStopped: return "stopped";
    case RunStatus::kFaulted: return "faulted";
  }
  return "unknown";
}

namespace {
std::vector<std::string> channel_names(const Controller& c, const ExperimentConfig& cfg) {
  std::vector<std::string> names;
  for (const auto& f : fixed_channels()) names.emplace_back(f.name);  // kFixedChannels of them
  for (auto n : c.internal_names()) names.emplace_back(n);
  if (cfg.excitation.enabled()) names.emplace_back(Experiment::kProbeChannel);
  return names;
}

std::unique_ptr<Controller> make_controller(const ControllerConfig& cc) {
  const ControllerInfo* info = find_controller(cc.type);
  if (!info) throw std::invalid_argument("unknown controller type '" + cc.type + "'");
  return create_controller(*info, cc.params);  // the one parameter check (ranges + cross-field rule)
}

std::unique_ptr<Backend> make_backend(const ExperimentConfig& cfg) {
  if (cfg.backend.type != "sim") throw std::invalid_argument("unknown backend type '" + cfg.backend.type + "'");
  return std::make_unique<SimulatedStage>(cfg.backend, cfg.dt);
}
}  // namespace

Experiment::Experiment(const ExperimentConfig& cfg, Recording recording)
    : Experiment(cfg, make_backend(cfg), recording) {}

Experiment::Experiment(const ExperimentConfig& cfg, std::unique_ptr<Backend> backend, Recording recording)
    : cfg_(cfg),
      recording_(recording),
      backend_(backend ? std::move(backend) : throw std::invalid_argument("no backend")),
      controller_(make_controller(cfg.controller)),
      reference_(cfg.reference),
      trace_(channel_names(*controller_, cfg),
             recording == Recording::kTrace ? static_cast<std::size_t>(cfg.total_steps()) : 0),
      metrics_acc_(cfg.metrics.from, cfg.metrics.to,
                   recording == Recording::kTrace ? 0 : static_cast<std::size_t>(cfg.run_steps())),
      diagnostics_acc_(cfg.backend.plant, cfg.metrics.from, cfg.metrics.to),
      settle_steps_(cfg.settle_steps()),
      total_steps_(cfg.total_steps()) {
  // plant-and-paper.md §3: at rest in equilibrium for the held voltage DAC(xd(t_first) k/a).
  const double t_first = -static_cast<double>(settle_steps_) * cfg_.dt;
  const auto& p = cfg_.backend.plant;
  const double u_hold = backend_->dac(reference_.at(t_first).xd * p[PeaStage::kK] / p[PeaStage::kA]);
  backend_->reset(cfg_.seed, u_hold);
  controller_->reset(cfg_.dt, u_hold);
  for (std::size_t i = 0; i < trace_.channels().size(); ++i) columns_.push_back(trace_.column_data(i));
  if (cfg_.excitation.enabled()) {
    // On the simulated stage the command delay is known: the probe at u is fed that far ahead so
    // that what reaches the stage at sample k carries exc_k (experiment/probe.hpp).
    const int lead = cfg_.backend.type == "sim" ? cfg_.backend.delay_samples : 0;
    const auto keep = recording == Recording::kTrace ? 0 : static_cast<std::size_t>(cfg_.run_steps());
    probe_.emplace(cfg_, lead, keep);
    exc_col_ = columns_.back();
  }
  // "from t_k >= time on", decided on the integer sample index: k dt in floating point can land
  // a hair below `time` (e.g. 0.0098 = 49 x 0.0002 evaluates to 0.009799999...).
  for (const auto& dist : cfg_.disturbances)
    disturbances_.push_back({static_cast<std::int64_t>(std::ceil(dist.time / cfg_.dt - 1e-9)), dist.amplitude});
  if (total_steps_ == 0) status_ = RunStatus::kCompleted;
}

bool Experiment::diverge(const char* why) noexcept {
  status_ = RunStatus::kDiverged;
  reason_ = why;
  return false;
}

RunStatus Experiment::advance(std::int64_t max_steps) noexcept {
  return recording_ == Recording::kTrace ? advance_impl<true>(max_steps) : advance_impl<false>(max_steps);
}

template <bool kRecordTrace>
RunStatus Experiment::advance_impl(std::int64_t max_steps) noexcept {
  const auto& lim = cfg_.limits;
  for (std::int64_t i = 0; i < max_steps && status_ == RunStatus::kRunning; ++i) {
    const std::int64_t k = done_ - settle_steps_;
    const double t = static_cast<double>(k) * cfg_.dt;
    const double y = backend_->read();                        // 1. measure
    const Setpoint r = reference_.at(t);
    // A probe at y is added to what the controller sees; one at u to the command (the limit
    // check is on the controller's own output).
    const double exc = probe_ ? probe_->at(k) : 0.0;
    const double y_seen = probe_ && probe_->at_y() ? y + exc : y;
    const double u_cmd = controller_->step({t, y_seen}, r);   // 2. control
    if (!std::isfinite(u_cmd)) { diverge("controller output is not finite"); break; }
    if (std::abs(u_cmd) > lim.max_abs_u_cmd) { diverge("controller output beyond limits.max_abs_u_cmd"); break; }
    const double u = backend_->write(probe_ && probe_->at_u() ? u_cmd + probe_->command_offset(k) : u_cmd);  // 3-4. DAC, hysteresis jump
    double d = 0.0;
    for (const auto& dist : disturbances_)
      if (k >= dist.first_sample) d += dist.amplitude;
    if constexpr (kRecordTrace) {
      const auto n = static_cast<std::size_t>(done_);  // the trace holds every sample: row n
      double* const* col = columns_.data();
      col[0][n] = t;
      col[1][n] = r.xd;
      col[2][n] = y;
      col[3][n] = backend_->true_position();
      col[4][n] = u;
      col[5][n] = y - r.xd;  // e = x - xd, measured (paper eq. 50)
      col[6][n] = d;
      const auto internals = controller_->internals();
      const std::size_t n_int = std::min(internals.size(), columns_.size() - kFixedChannels);
      for (std::size_t j = 0; j < n_int; ++j) col[kFixedChannels + j][n] = internals[j];
      if (exc_col_) exc_col_[n] = exc;
      trace_.commit_row();
    } else {  // what metrics() and diagnostics() read from the trace's t, xd, x, x_true and u columns
      metrics_acc_.add(t, r.xd, y, backend_->true_position(), u);
      diagnostics_acc_.add(t, u, y);
      if (probe_) probe_->add(t, exc, u, y);
    }
    backend_->advance(cfg_.dt, d);                            // 5. integrate the sample
    ++done_;
    // A hardware fault (safety window, link lost, e-stop) ends the run with the backend's reason;
    // the row of the sample that faulted is kept.
    if (const char* why = backend_->fault_reason()) { fault(why); break; }
    if (!backend_->healthy()) { diverge("plant state is not finite"); break; }
    const double x = backend_->true_position();  // NaN on hardware: the comparison is false
    if (std::abs(x) > lim.max_abs_x) { diverge("position beyond limits.max_abs_x"); break; }
    if (done_ >= total_steps_) status_ = RunStatus::kCompleted;
  }
  return status_;
}

Metrics Experiment::metrics(double from, double to) const {
  return compute_metrics(trace_.channel(0), trace_.channel(1), trace_.channel(2), trace_.channel(3),
                         trace_.channel(4), from, to);
}

std::optional<ProbeAnalysis> Experiment::loop_response() const {
  if (!probe_) return std::nullopt;
  if (recording_ == Recording::kMetricsOnly) return probe_->analyse();
  return analyse_probe(cfg_, trace_.channel(0), trace_.channel(kProbeChannel), trace_.channel(4), trace_.channel(2),
                       cfg_.metrics.from, cfg_.metrics.to);
}

Metrics Experiment::metrics() const {
  if (recording_ == Recording::kMetricsOnly) return metrics_acc_.result();
  return metrics(cfg_.metrics.from, cfg_.metrics.to);
}

RunDiagnostics Experiment::diagnostics() const {
  if (recording_ == Recording::kMetricsOnly) return diagnostics_acc_.result();
  return diagnose_run(trace_.channel(0), trace_.channel(4), trace_.channel(2), cfg_.backend.plant, cfg_.metrics.from,
                      cfg_.metrics.to);
}

}  // namespace pealab

#pragma once
// Typed experiment description. Built and range-checked at the JSON edge (server/json), so the
// core only ever sees valid values.
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "backend/backend_config.hpp"
#include "plant/pea_stage.hpp"
#include "signal/excitation.hpp"
#include "signal/reference.hpp"

namespace pealab {

/// An input disturbance; `amplitude` is in um of equivalent static displacement (plant-and-paper.md §7).
struct DisturbanceConfig {
  enum class Type { kStep };
  Type type = Type::kStep;
  double time = 0.0;       ///< s, the step starts at t_k >= time
  double amplitude = 0.0;  ///< um
};

struct ControllerConfig {
  std::string type = "open_loop";
  std::vector<double> params;  ///< schema order; empty = the type's defaults
};

/// Window [from, to) of the metrics (s). Defaults: the whole run after t = 0.
struct MetricsWindow {
  double from = 0.0;
  double to = INFINITY;
};

/// Beyond these a run ends as `diverged` (the loop stops before the value reaches the DAC).
struct DivergenceLimits {
  double max_abs_u_cmd = 1e4;  ///< V: a command 1000x the DAC range means the loop is lost
  double max_abs_x = 1e3;      ///< um: true position far outside any physical stroke
};

/// Real-time loop policy of a run on a hardware stage.
struct RealtimeConfig {
  /// N = fault the run after N overruns in a row (the default: 10); 0 = count overruns and go on.
  int max_consecutive_overruns = 10;
};

struct ExperimentConfig {
  std::string name = "experiment";
  std::string scenario;   ///< optional tag, e.g. "sine_1hz" for the paper's scenarios
  double duration = 5.0;  ///< s after t = 0
  double settle = 1.0;    ///< s of hold before t = 0 (the controller runs, the reference holds)
  double dt = 2e-4;       ///< s, control and sample period
  std::uint64_t seed = 1;
  BackendConfig backend;
  ReferenceConfig reference;
  std::vector<DisturbanceConfig> disturbances;
  ControllerConfig controller;
  MetricsWindow metrics;
  DivergenceLimits limits;
  RealtimeConfig realtime;
  /// A loop probe at the plant input or output (none by default): recorded as channel `exc`,
  /// analysed by experiment/probe (S, T, PS/KS and margins).
  ExcitationConfig excitation;

  /// Number of settle samples and of samples after t = 0.
  std::int64_t settle_steps() const noexcept { return std::llround(settle / dt); }
  std::int64_t run_steps() const noexcept { return std::llround(duration / dt); }
  std::int64_t total_steps() const noexcept { return settle_steps() + run_steps(); }
};

}  // namespace pealab

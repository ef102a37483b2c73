#pragma once
// Controller interface (ARCHITECTURE.md): reset() in setup, step() in the loop, internals() for
// traces, set_param() for live tuning. The loop that calls step() owns timing.
#include <array>
#include <cmath>
#include <cstddef>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "common/param_schema.hpp"
#include "signal/reference.hpp"

namespace pealab {

/// What a sensor gives at one sample: time (s) and measured position (um).
struct Measurement {
  double t = 0.0;
  double x = 0.0;
};

/// Base of all controllers. Parameters are a fixed vector in schema order.
class Controller {
 public:
  virtual ~Controller() = default;

  /// Registry name, e.g. "open_loop".
  virtual std::string_view type() const noexcept = 0;
  /// Parameter schema (name, unit, default, range, help), in the order of `params()`.
  virtual ParamSchema schema() const noexcept = 0;
  /// Names of the internal signals exposed by `internals()` (recorded as trace channels).
  virtual std::span<const std::string_view> internal_names() const noexcept = 0;

  /// Setup: sample time dt (s) and the voltage the stage rests at before the first step.
  virtual void reset(double dt, double u_hold) = 0;
  /// Real-time: one control step; returns the commanded voltage (V, before the DAC).
  /// Must not allocate, lock, log or throw. A non-finite return means the controller diverged.
  virtual double step(const Measurement& y, const Setpoint& r) noexcept = 0;
  /// Real-time: current values of the internal signals (same order as internal_names()).
  virtual std::span<const double> internals() const noexcept = 0;

  /// Current parameter values (schema order).
  std::span<const double> params() const noexcept { return params_; }
  /// Live tuning: sets parameter `index` if in range; returns false (and changes nothing) otherwise.
  /// Real-time safe; derived quantities are refreshed by `on_params_changed()`.
  bool set_param(std::size_t index, double value) noexcept {
    const auto s = schema();
    if (index >= s.size() || !param_in_range(s[index], value)) return false;
    params_[index] = value;
    on_params_changed();
    return true;
  }

 protected:
  explicit Controller(std::span<const double> values) : params_(values.begin(), values.end()) {}
  /// Recomputes cached quantities after a parameter change (must be real-time safe).
  virtual void on_params_changed() noexcept {}
  double p(std::size_t i) const noexcept { return params_[i]; }

 private:
  std::vector<double> params_;  // sized once at construction
};

/// Everything the registry knows about one controller type.
struct ControllerInfo {
  std::string_view type;
  std::string_view label;        ///< human name, e.g. "PID+DOB"
  std::string_view description;  ///< one line, cites the paper's equations
  ParamSchema schema;
  std::span<const std::string_view> internal_names;
  std::unique_ptr<Controller> (*create)(std::span<const double> params);
};

/// All registered controller types (open_loop first).
std::span<const ControllerInfo> controller_registry() noexcept;
/// The registry entry for `type`, or nullptr.
const ControllerInfo* find_controller(std::string_view type) noexcept;
/// Schema defaults of `info` (the paper's Table 1 values for the paper's controllers).
std::vector<double> default_params(const ControllerInfo& info);

}  // namespace pealab

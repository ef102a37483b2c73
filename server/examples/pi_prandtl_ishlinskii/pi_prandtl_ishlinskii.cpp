// Example pealab plugin: PI feedback plus an inverse Prandtl-Ishlinskii hysteresis feedforward,
// the classic piezo baseline (e.g. Kuhnen & Janocha 2001; Gu et al., "Modeling and control of
// piezo-actuated nanopositioning stages: a survey", IEEE T-ASE 2016, Section III).
//   u_ff = H^-1[xd - x0]                      (inverse PI model, prandtl_ishlinskii.hpp)
//   u    = u_ff + kp e + ki int e dt,  e = xd - x, clamped to [u_min, u_max] (no integration
//          while the command saturates in the direction of e)
// The PI model (x0, w_0..w_n, r_1..r_n, n operators) is fitted by least squares from an
// open-loop run with `pi_fit` (pi_fit.cpp); the defaults are that fit on the simulated stage.
#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

#include "control/plugin_api.hpp"
#include "prandtl_ishlinskii.hpp"

namespace {

using namespace pealab;
using pi_hysteresis::kMaxOperators;

enum Param : std::size_t {
  kKp, kKi, kUMin, kUMax, kN, kX0,
  kW0, kW1, kW2, kW3, kW4, kW5, kW6, kW7, kW8,
  kR1, kR2, kR3, kR4, kR5, kR6, kR7, kR8,
  kParamCount
};

// Defaults: `pi_fit ol.csv --operators 4 --from 1.0` on the open-loop 1 Hz sine of the simulated
// stage (web/docs/guides/own-controller.md; r5..r8 continue the even spacing, unused at n = 4);
// kp, ki by hand: crossover ~ 20 Hz, below the stage's 28 Hz resonance.
constexpr std::array<ParamSpec, kParamCount> kSchema{{
    {"kp", "V/um", 0.1, 0.0, 100.0, "proportional gain of the feedback"},
    {"ki", "V/(um s)", 120.0, 0.0, 1e6, "integral gain of the feedback (crossover ~ ki a/k rad/s)"},
    {"u_min", "V", 0.0, -1000.0, 1000.0, "actuator range low end (anti-windup)"},
    {"u_max", "V", 10.0, -1000.0, 1000.0, "actuator range high end (anti-windup)"},
    {"n", "-", 4.0, 0.0, 8.0, "play operators beyond the linear one (0: a linear inverse)", true},
    {"x0", "um", -0.006645, -1e4, 1e4, "model offset: x = x0 + sum w_i z_{r_i}[u]"},
    {"w0", "um/V", 0.7190, 1e-6, 1e6, "weight of the linear operator r_0 = 0"},
    {"w1", "um/V", 0.3346, -1e6, 1e6, "weight of play operator 1"},
    {"w2", "um/V", -0.06166, -1e6, 1e6, "weight of play operator 2"},
    {"w3", "um/V", 0.1207, -1e6, 1e6, "weight of play operator 3"},
    {"w4", "um/V", -0.06422, -1e6, 1e6, "weight of play operator 4"},
    {"w5", "um/V", 0.0, -1e6, 1e6, "weight of play operator 5"},
    {"w6", "um/V", 0.0, -1e6, 1e6, "weight of play operator 6"},
    {"w7", "um/V", 0.0, -1e6, 1e6, "weight of play operator 7"},
    {"w8", "um/V", 0.0, -1e6, 1e6, "weight of play operator 8"},
    {"r1", "V", 0.3807, 0.0, 1e3, "threshold of play operator 1"},
    {"r2", "V", 0.7613, 0.0, 1e3, "threshold of play operator 2"},
    {"r3", "V", 1.142, 0.0, 1e3, "threshold of play operator 3"},
    {"r4", "V", 1.523, 0.0, 1e3, "threshold of play operator 4"},
    {"r5", "V", 1.904, 0.0, 1e3, "threshold of play operator 5"},
    {"r6", "V", 2.284, 0.0, 1e3, "threshold of play operator 6"},
    {"r7", "V", 2.665, 0.0, 1e3, "threshold of play operator 7"},
    {"r8", "V", 3.046, 0.0, 1e3, "threshold of play operator 8"},
}};

constexpr std::array<SignalSpec, 3> kSignals{{
    {"u_ff", "V", "u", "inverse Prandtl-Ishlinskii feedforward H^-1[xd - x0]"},
    {"u_fb", "V", "u", "PI feedback kp e + ki int e"},
    {"x_model", "um", "", "PI model output for the applied command (its fit quality, live)"},
}};

constexpr std::array<TuneDim, 2> kTuning{{{"kp", 1e-3, 10.0, true}, {"ki", 1.0, 1e4, true}}};

constexpr std::array<PresetValue, 2> kFeedforwardOnly{{{"kp", 0.0}, {"ki", 0.0}}};
constexpr std::array<PresetSpec, 1> kPresets{{{"feedforward_only", "the inverse model alone (no feedback)", kFeedforwardOnly}}};

pi_hysteresis::PlayBank model_of(std::span<const double> v) {
  pi_hysteresis::PlayBank m;
  m.n = static_cast<std::size_t>(v[kN]);
  m.r[0] = 0.0;
  m.w[0] = v[kW0];
  for (std::size_t i = 1; i <= m.n; ++i) {
    m.w[i] = v[kW0 + i];
    m.r[i] = v[kR1 + i - 1];
  }
  return m;
}

// Cross-field rules: an actuator range, increasing thresholds, an invertible model.
std::optional<ParamError> validate(std::span<const double> v) {
  if (!(v[kUMax] > v[kUMin])) return ParamError{"u_max", "must be greater than u_min (" + std::to_string(v[kUMin]) + ")"};
  const auto n = static_cast<std::size_t>(v[kN]);
  for (std::size_t i = 1; i <= n; ++i) {
    const double prev = i == 1 ? 0.0 : v[kR1 + i - 2];
    if (!(v[kR1 + i - 1] > prev))
      return ParamError{"r" + std::to_string(i), "thresholds must increase: r" + std::to_string(i) + " > " +
                                                     (i == 1 ? std::string("0") : "r" + std::to_string(i - 1))};
  }
  double sum = 0.0;
  for (std::size_t i = 0; i <= n; ++i) {
    sum += v[kW0 + i];
    if (!(sum > 0.0))
      return ParamError{"w" + std::to_string(i), "w0 + ... + w" + std::to_string(i) +
                                                     " must be positive (else the model has no inverse)"};
  }
  return std::nullopt;
}

class PiPrandtlIshlinskii final : public PluginController {
 public:
  explicit PiPrandtlIshlinskii(std::span<const double> v) {
    std::copy(v.begin(), v.end(), v_.begin());
    configure();
  }

  void reset(double dt, double u_hold) override {
    if (!(dt > 0.0)) throw std::invalid_argument("dt must be positive");
    dt_ = dt;
    u_hold_ = u_hold;
    first_ = true;
    internals_.fill(0.0);
  }

  double step(const Measurement& y, const Setpoint& r) override {
    const double target = r.xd - v_[kX0];
    if (first_) {  // operators at rest where the stage rests: no start-up jump
      inverse_.rest(target);
      model_.rest(u_hold_);
    }
    const double u_ff = inverse_.step(target);
    const double e = r.xd - y.x;
    if (first_) {
      integral_ = u_hold_ - u_ff - v_[kKp] * e;  // bumpless: start at the held voltage
      first_ = false;
    }
    const double u_try = u_ff + v_[kKp] * e + integral_ + v_[kKi] * e * dt_;
    const bool push_hi = u_try > v_[kUMax] && e > 0.0, push_lo = u_try < v_[kUMin] && e < 0.0;
    if (!push_hi && !push_lo) integral_ += v_[kKi] * e * dt_;
    const double u_fb = v_[kKp] * e + integral_;
    const double u = u_ff + u_fb;
    const double applied = std::clamp(u, v_[kUMin], v_[kUMax]);
    internals_ = {u_ff, u_fb, v_[kX0] + model_.step(applied)};
    return u;
  }

  std::span<const double> internals() const override { return internals_; }

  void set_params(std::span<const double> values) override {
    const auto old_n = static_cast<std::size_t>(v_[kN]);
    std::copy(values.begin(), values.end(), v_.begin());
    auto keep_inv = inverse_.z, keep_model = model_.z;
    configure();
    if (static_cast<std::size_t>(v_[kN]) == old_n) {  // same operators: keep their memory
      inverse_.z = keep_inv;
      model_.z = keep_model;
    }
  }

 private:
  void configure() {
    model_ = model_of(v_);
    if (!pi_hysteresis::invert(model_, inverse_)) throw std::invalid_argument("the PI model has no inverse");
  }

  std::array<double, kParamCount> v_{};
  pi_hysteresis::PlayBank model_, inverse_;
  double dt_ = 0.0, u_hold_ = 0.0, integral_ = 0.0;
  bool first_ = true;
  std::array<double, 3> internals_{};
};

std::unique_ptr<PluginController> create(std::span<const double> v) { return std::make_unique<PiPrandtlIshlinskii>(v); }

const std::array<PluginDescriptor, 1> kDescriptors{{
    {{"pi_prandtl_ishlinskii", "PI + inverse PI model",
      "PI feedback plus an inverse Prandtl-Ishlinskii hysteresis feedforward (plugin example; play operators, "
      "Kuhnen & Janocha 2001)",
      kSchema, kSignals, kTuning, kPresets, &validate, 100},
     &create},
}};

}  // namespace

PEALAB_PLUGIN("pi_prandtl_ishlinskii", kDescriptors)

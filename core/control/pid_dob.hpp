#pragma once
#include "control/controller.hpp"
#include "control/filters.hpp"
#include "plant/bouc_wen_hysteresis.hpp"

namespace pealab {

/// PID with a disturbance observer (paper Section 5.1.1, eqs. (45)-(46)).
///   e = xd - x   (eq. (46) with e = x - xd as printed would be positive feedback)
///   u = kp e + ki int e dt + kd e' - d_hat
///   d_hat = Q Gn^-1 y - Q u_sat,  Gn = a_hat/(m_hat s^2 + b_hat s + k_hat),  Q = 1/(tau_q s + 1)^2
/// Q has relative degree 2 so that Q Gn^-1 is proper (Gn has relative degree 2); tau_q =
/// 1/(2 pi q_bandwidth_hz) is Table 1's gamma_1. Q Gn^-1 y = (m y_f'' + b y_f' + k y_f)/a with
/// y_f = Q y (FOH, exact); Q u_sat is exact ZOH of the held command. The integrator is clamped
/// (no integration while saturated in the direction of e) and d_hat sees the saturated command,
/// so neither winds up when the DAC saturates. e' uses the filtered derivative s/(tau_v s+1)^2 y.
///
/// Two degrees of freedom (`feedforward`, not in the paper): 1 adds the nominal model's inverse
/// on the reference's exact derivatives, u_ff = (m_hat xd'' + b_hat xd' + k_hat xd)/a_hat, so the
/// feedback only has to correct what Gn does not describe; 2 also inverts the hysteresis with a
/// nominal Bouc-Wen model (bw_*_hat, PLANT.md's identified-stage values) driven by the applied
/// input, u_ff += w_hat/dp_hat (the stage sees dp u - w: the static gain dp_hat = a_hat/k_hat),
/// solved for the current sample by fixed-point iteration (|dw/du| <= A dp: a contraction). The
/// DOB sees u_sat - w_hat/dp_hat (the input the linear model gets), so it estimates what the
/// inverse leaves and does not cancel the inverse a second time.
class PidDob final : public Controller {
 public:
  enum Param : std::size_t {
    kKp, kKi, kKd, kQBandwidth, kMHat, kBHat, kKHat, kAHat, kVBandwidth, kUMin, kUMax,
    kFeedforward, kBwAHat, kBwBHat, kBwGHat, kParamCount
  };
  enum Internal : std::size_t { kUPid, kDHat, kEInt, kVHat, kUFf, kInternalCount };
  static ParamSchema param_schema() noexcept;
  static std::span<const std::string_view> names() noexcept;

  explicit PidDob(std::span<const double> params) : Controller(params) {}
  std::string_view type() const noexcept override { return "pid_dob"; }
  ParamSchema schema() const noexcept override { return param_schema(); }
  std::span<const std::string_view> internal_names() const noexcept override { return names(); }
  void reset(double dt, double u_hold) override;
  double step(const Measurement& y, const Setpoint& r) noexcept override;
  std::span<const double> internals() const noexcept override { return internals_; }

 protected:
  void on_params_changed() noexcept override;

 private:
  double dt_ = 0.0, u_prev_ = 0.0, integral_ = 0.0;
  bool first_ = true;
  LowPass2<1> q_y_, q_u_, vel_;
  BoucWenHysteresis hyst_{0.0, 0.0, 0.0, 0.0};  // feedforward 2: the nominal hysteresis, at u_prev_
  std::array<double, kInternalCount> internals_{};
};

}  // namespace pealab

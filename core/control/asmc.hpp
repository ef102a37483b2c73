#pragma once
#include "control/controller.hpp"
#include "control/filters.hpp"
#include "plant/bouc_wen_hysteresis.hpp"

namespace pealab {

/// Adaptive sliding mode control with a nominal-model servo (paper Section 5.1.2, eq. (47)).
/// Nominal model Gn: m_n x_n'' + b_n x_n' + k_n x_n = u_n, driven by the computed-torque servo
///   u_n = m_n (xd'' + k_v e_r' + k_p e_r) + b_n x_n' + k_n x_n,   e_r = xd - x_n,
/// so the nominal loop is x_n'' = xd'' + k_v (xd' - x_n') + k_p (xd - x_n) whatever m_n, b_n, k_n
/// are (they cancel; they only shape the recorded u_n). We integrate that loop exactly for a
/// forcing xd'' + k_v xd' + k_p xd linear between samples (FOH, augmented e^{Ah} in set-up), so
/// x_n stays continuous even for a step reference. x_n starts at the first measured position,
/// at rest.
/// The stage input is the bracket of eq. (47), with e_p = x - x_n, sigma2 = e_p' + lambda2 e_p:
///   u = (1/a_hat) [m_hat x_n'' - m_hat lambda2 e_p' + b_hat x' + k_hat x - e_p - k_c sigma2
///                  - k_s sat(sigma2/epsilon)]
/// (x_n'' = xd'' once the nominal loop has converged, as printed). Adaptive switching gain:
/// k_s' = k_s_rate |sigma2| outside the boundary layer |sigma2| > epsilon, 0 inside (Table 1
/// gives no rate: 0 keeps Table 1's fixed k_s). x' is the filtered derivative s/(tau_v s+1)^2 x.
///
/// `feedforward` (not in the paper): the bracket already holds the nominal model's inverse of
/// x_n, m_hat x_n'' + b_hat x_n' + k_hat x_n (with b_hat x' + k_hat x = that + b_hat e_p' + k_hat
/// e_p), and x_n converges to xd; 1 takes the reference itself as the nominal trajectory (x_n =
/// xd, x_n' = xd', x_n'' = xd'': the inverse on its exact derivatives from the first sample, the
/// nominal servo bypassed); 2 also inverts the hysteresis with a nominal Bouc-Wen model driven by
/// the applied input, u += w_hat/dp_hat, dp_hat = a_hat/k_hat (as PID+DOB's feedforward 2).
class Asmc final : public Controller {
 public:
  enum Param : std::size_t {
    kMN, kBN, kKN, kKp, kKv, kMHat, kBHat, kKHat, kAHat, kLambda2, kKc, kKs, kEpsilon,
    kKsRate, kVBandwidth, kFeedforward, kBwAHat, kBwBHat, kBwGHat, kUMin, kUMax, kParamCount
  };
  enum Internal : std::size_t { kXN, kEP, kSigma2, kKsHat, kUN, kVHat, kUFf, kInternalCount };
  static ParamSchema param_schema() noexcept;
  static std::span<const std::string_view> names() noexcept;

  explicit Asmc(std::span<const double> params) : Controller(params) {}
  std::string_view type() const noexcept override { return "asmc"; }
  ParamSchema schema() const noexcept override { return param_schema(); }
  std::span<const std::string_view> internal_names() const noexcept override { return names(); }
  void reset(double dt, double u_hold) override;
  double step(const Measurement& y, const Setpoint& r) noexcept override;
  std::span<const double> internals() const noexcept override { return internals_; }

 protected:
  void on_params_changed() noexcept override;

 private:
  double dt_ = 0.0, k_s_hat_ = 0.0;
  bool first_ = true;
  Eigen::Matrix2d phi_n_ = Eigen::Matrix2d::Identity();  // nominal loop: e^{A h}
  Eigen::Vector2d g0_ = Eigen::Vector2d::Zero(), g1_ = Eigen::Vector2d::Zero();  // FOH input columns
  Eigen::Vector2d zn_ = Eigen::Vector2d::Zero();  // x_n, x_n'
  double f_prev_ = 0.0;                           // forcing at the last sample
  LowPass2<1> vel_;
  double u_prev_ = 0.0;                           // the last applied (saturated) input
  BoucWenHysteresis hyst_{0.0, 0.0, 0.0, 0.0};    // feedforward 2: the nominal hysteresis, at u_prev_
  std::array<double, kInternalCount> internals_{};
};

}  // namespace pealab

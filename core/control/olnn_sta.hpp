#pragma once
// pealab's own controller in the OLNN family (issue 12 §4): composite-learning online network
// feedforward + super-twisting integral sliding mode.
#include <array>

#include <Eigen/Core>

#include "control/controller.hpp"
#include "control/filters.hpp"

namespace pealab {

/// OLNN-STA: composite-learning online neural network + super-twisting sliding mode.
///
/// Network (linear in its weights, like eq. (7), but written u = Theta Y: the input that moves the
/// stage along (x, x', x'')), n = 7 neurons, every one O(1) on the paper's references:
///   Y(x, v, xdd) = [ xdd/a_s, 1, (x - x0)/x_s, v/v_s, h/r, q/x_s, h4/(4r) ]
///     xdd/a_s     inertia (the paper's c* xdd, eq. (7)), a_s = `accel_scale` (um/s^2)
///     1, x - x0   offset and stiffness k x/a (x0 = the first measured position)
///     v/v_s       damping b x'/a: the velocity term eq. (49) lacks (Phi over [x, x'], eq. (7))
///     h/r         hysteretic neuron, a Duhem (Bouc-Wen-like) operator of the motion:
///                   h' = v - |v| h/r,  |h| < r = `hyst_width` (um)
///                 it saturates at +-r after a path of ~r, as the stage's loop does; h4 is
///                 the same operator 4x wider: the two together approximate a loop whose
///                 branches bend at different rates (Bouc-Wen's B + G and B - G)
///     q/x_s       creep neuron q = x - x/(tau_c s + 1), the slow relaxation (tau_c = `creep_tau`)
/// (the paper's sigmoids of eq. (49) are left out: over 3..7 um they are nearly collinear with
/// 1 and x, so they add ill-conditioned directions, not shape).
///
/// Control law, e = x - xd (eq. (27)), e' = s/(tau_v s + 1)^2 e: the error is filtered, not y
/// alone, because v_hat - xd' with v_hat = s/(tau_v s + 1)^2 y carries the filter's lag of the
/// reference's own velocity (2 tau_v w |xd'|: 2.5 um/s at 10 Hz with 1 kHz), a fake velocity
/// error that an integral loop balances with a real position error (~2.4 nm at 10 Hz):
///   sigma = e' + lambda e + lambda_i int e            integral sliding surface (eq. (28) + I)
///   u_ff  = Theta_hat Y_d,  Y_d = Y(xd, xd', xd'')    desired compensation: the regressor runs on
///                                                     the reference (noise-free, h_d, q_d too)
///   u_fb  = -k_sigma sigma - k_1 |sigma|^(1/2) s(sigma) + z,   z' = -k_2 s(sigma)
///           s(sigma) = sat(sigma/phi) (boundary layer; phi = 0: sign, the textbook super-twisting
///           algorithm, whose control is continuous anyway), replacing eq. (44)'s k_s sign(sigma)
///   d_hat = Theta_hat Psi - u_f                       the network's prediction error is an
///                                                     input-referred disturbance estimate: a
///                                                     DOB (eq. (45)) whose model is the learnt
///                                                     one, no nominal model (`k_dob`, 0 = off)
///   u     = u_ff + u_fb - k_dob d_hat
/// Composite learning of Theta_hat:
///   Theta_hat' = rho (N - M Theta_hat)                   prediction error, eqs. (10)-(17) with
///                                                        Psi = Q^2 Y(y, v_hat, y''), u_f = Q^2 u
///              + gamma_s Y_d u_fb / (1 + Y_d^T Y_d)      tracking error (feedback-error learning:
///                                                        what the feedback still supplies is what
///                                                        the feedforward lacks)
/// The prediction part identifies the stage's inverse from what it did (rate set by the
/// excitation: a single tone leaves xdd collinear with x, the hybrid test's two tones excite c);
/// the tracking part shapes u_ff so that sigma -> 0 even in directions the prediction cannot see,
/// and moves the step disturbance's offset into the bias weight.
///
/// Discretisation (sample h): Q^2 as in OnlineNeuralNetwork (FOH for positions and functions of
/// them, ZOH for u); M, N exact for Psi held over a sample; Theta, z and int e explicit Euler,
/// applied from the next sample (Theta's step is stable for rho h < 2); h and q exact for v, x
/// held over the sample. Anti-windup: z and int e stop while the command saturates in the
/// direction they push. Start (bumpless): filters at rest, Theta_hat = [c_hat0 a_s, u_hold, 0...].
/// Invariants (constructor): u_min < u_max, phi >= 0, every scale > 0 (the schema's ranges).
class OlnnSta final : public Controller {
 public:
  static constexpr int kN = 7;  ///< neurons of Y
  static constexpr double kWide = 4.0;  ///< width of the second hysteretic neuron, in r
  using Vec = Eigen::Matrix<double, kN, 1>;
  using Mat = Eigen::Matrix<double, kN, kN>;

  enum Param : std::size_t {
    kLambda, kLambdaI, kKSigma, kK1, kK2, kPhi, kRho, kGammaS, kMu, kNu, kGamma, kAccelScale, kVScale,
    kXScale, kHystWidth, kCreepTau, kCHat0, kKDob, kVBandwidth, kUMin, kUMax, kParamCount
  };
  enum Internal : std::size_t {
    kUFf, kUFb, kZ, kSigma, kCHat, kTheta1, kUHat = kTheta1 + kN - 1, kUF, kHD, kDHat, kInternalCount
  };
  static ParamSchema param_schema() noexcept;
  static std::span<const std::string_view> names() noexcept;

  /// Throws std::invalid_argument "controller.params.<field>: ..." when an invariant fails.
  explicit OlnnSta(std::span<const double> params);
  std::string_view type() const noexcept override { return "olnn_sta"; }
  ParamSchema schema() const noexcept override { return param_schema(); }
  std::span<const std::string_view> internal_names() const noexcept override { return names(); }
  void reset(double dt, double u_hold) override;
  double step(const Measurement& y, const Setpoint& r) noexcept override;
  std::span<const double> internals() const noexcept override { return internals_; }

  /// Theta_hat in the units of Y (V per unit neuron).
  const Vec& theta() const noexcept { return theta_; }
  /// c_hat = Theta_hat_0 / a_s (V s^2/um), the estimate of m/a.
  double c_hat() const noexcept { return theta_[0] / p(kAccelScale); }
  /// Sum of Psi Psi^T's filter M (eq. (10)).
  const Mat& M() const noexcept { return M_; }

 protected:
  void on_params_changed() noexcept override;

 private:
  /// Cached coefficients (refreshed by on_params_changed()).
  struct Coeffs {
    double decay = 1.0;       // e^{-mu h}
    double creep = 0.0;       // 1 - e^{-h/tau_c}
    double inv_as = 1.0, inv_vs = 1.0, inv_xs = 1.0, inv_r = 1.0;
  };
  /// The features [1, x~, v, h, q] of Y (without the inertia entry) in the units of Y.
  Eigen::Matrix<double, kN - 1, 1> features(double x, double v, const Eigen::Array2d& h, double q) const noexcept;
  /// Duhem operators h' = v - |v| h/r_i (r_i = r, 4r), exact for v held over one sample.
  Eigen::Array2d duhem(const Eigen::Array2d& h, double v) const noexcept;

  double dt_ = 0.0, u_prev_ = 0.0, x0_ = 0.0;
  bool first_ = true;
  Coeffs c_;
  // Controller state (separate from the parameters).
  double e_int_ = 0.0, z_ = 0.0;
  Eigen::Array2d h_m_ = Eigen::Array2d::Zero(), h_d_ = Eigen::Array2d::Zero();  // hysteretic neurons
  double lp_m_ = 0.0, lp_d_ = 0.0;  // creep neuron states (measurement, reference)
  LowPass2<1> vel_, vel_e_, qx_, qu_;  // velocity of y, of e; Q^2 on y (for y'') and on u
  LowPass2<kN - 1> qf_;              // Q^2 on the features
  Mat M_ = Mat::Zero();
  Vec N_ = Vec::Zero(), theta_ = Vec::Zero();
  std::array<double, kInternalCount> internals_{};
};

}  // namespace pealab

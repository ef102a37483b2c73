#pragma once
// The singularity-free online neural network of paper Section 3 (eqs. (6)-(17)).
#include <Eigen/Core>

#include "control/filters.hpp"

namespace pealab {

/// Online identification of c* xdd = W* Phi(x) + u + zeta (eq. (7)) in its filtered form (8):
///   u_f = Theta Psi,  Theta = [c, -W],  Psi = [xdd_f; Phi_f(x)]  (n = 8 neurons, eq. (49)).
/// Filtering: the paper filters with Q = 1/(gamma s + 1) and gets xdd_f from the filtered
/// *observed velocity* (eq. (9)). We observe the velocity itself with the same filter, so every
/// signal of (8) passes through Q^2 = 1/(gamma s + 1)^2: xdd_f = s^2 Q^2 x, Phi_f = Q^2 Phi(x),
/// u_f = Q^2 u. One filter for all keeps (8) an identity (no phase mismatch between regressor
/// and target). Positions are FOH (exact for x linear between samples), u is ZOH (exact).
/// Regressors (10)-(11), exact for Psi held over a sample:
///   M_k = e^{-mu h} M_{k-1} + (1 - e^{-mu h}) Psi Psi^T/(nu + Psi^T Psi)
///   N_k = e^{-mu h} N_{k-1} + (1 - e^{-mu h}) Psi u_f/(nu + Psi^T Psi)
/// Update law (17), Theta' = rho Xi, Xi = N - M Theta (eq. (15)), explicit Euler:
///   Theta_k = Theta_{k-1} + rho h (N_k - M_k Theta_{k-1}).
/// The eigenvalues of M lie in [0, 1), so the Euler step is stable for rho h < 2 (rho < 1e4 at
/// 5 kHz); beyond that the weights blow up and the controller reports divergence.
class OnlineNeuralNetwork {
 public:
  static constexpr int kNeurons = 8;
  static constexpr int kDim = kNeurons + 1;
  using Basis = Eigen::Matrix<double, kNeurons, 1>;
  using Vec = Eigen::Matrix<double, kDim, 1>;
  using Mat = Eigen::Matrix<double, kDim, kDim>;

  /// Basis of eq. (49): sigmoids of 0.1x, 0.2x, 0.5x, x and the products phi1^2, phi2^2,
  /// phi1 phi2, phi3 phi4 (x in um). One exp: exp(-0.2x) = e^2, exp(-0.5x) = e^5, exp(-x) = e^10.
  static Basis basis(double x) noexcept;

  /// gamma (s), mu (1/s), nu (-), rho (1/s), sample time h (s). Real-time safe.
  void configure(double gamma, double mu, double nu, double rho, double h) noexcept;
  /// Starts at rest at position x0 under the held input u0: filters at rest, M = N = 0 (eqs.
  /// (10)-(11)), c_hat = c0 and W_hat the minimum-norm weights with -W_hat Phi(x0) = u0, so a
  /// controller built on the network starts bumpless.
  void reset(double x0, double u0, double c0) noexcept;
  /// One sample: measured position x_k and the input u_{k-1} held over the last sample.
  void step(double x, double u_prev) noexcept;

  /// Theta_hat = [c_hat, -W_hat].
  const Vec& theta() const noexcept { return theta_; }
  double c_hat() const noexcept { return theta_[0]; }
  /// W_hat_i, i = 0..7.
  double w_hat(int i) const noexcept { return -theta_[i + 1]; }
  /// u_nn = -W_hat Phi(x) at the last position (eq. (44)).
  double u_nn() const noexcept { return theta_.tail<kNeurons>().dot(phi_); }
  /// Estimated filtered input u_hat = Theta_hat Psi (Section 5.1.3) and the filtered input u_f.
  double u_hat() const noexcept { return theta_.dot(psi_); }
  double u_f() const noexcept { return uf_.value()[0]; }
  const Vec& psi() const noexcept { return psi_; }
  const Mat& M() const noexcept { return M_; }
  const Basis& phi() const noexcept { return phi_; }
  bool finite() const noexcept { return std::isfinite(theta_.sum()); }

 private:
  using In = Eigen::Matrix<double, kDim, 1>;  // channel 0: x, 1..8: Phi(x)
  LowPass2<kDim> xf_;
  LowPass2<1> uf_;
  double decay_ = 1.0, nu_ = 0.1, rho_h_ = 0.0;
  Mat M_ = Mat::Zero();
  Vec N_ = Vec::Zero(), theta_ = Vec::Zero(), psi_ = Vec::Zero();
  Basis phi_ = Basis::Zero();
};

}  // namespace pealab

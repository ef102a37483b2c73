#include "control/online_neural_network.hpp"

namespace pealab {

OnlineNeuralNetwork::Basis OnlineNeuralNetwork::basis(double x) noexcept {
  const double e1 = std::exp(-0.1 * x), e2 = e1 * e1, e5 = e2 * e2 * e1, e10 = e5 * e5;
  const double p1 = 1.0 / (1.0 + e1), p2 = 1.0 / (1.0 + e2), p3 = 1.0 / (1.0 + e5), p4 = 1.0 / (1.0 + e10);
  Basis b;
  b << p1, p2, p3, p4, p1 * p1, p2 * p2, p1 * p2, p3 * p4;
  return b;
}

void OnlineNeuralNetwork::configure(double gamma, double mu, double nu, double rho, double h) noexcept {
  xf_.configure(gamma, h);
  uf_.configure(gamma, h);
  decay_ = std::exp(-mu * h);
  nu_ = nu;
  rho_h_ = rho * h;
}

void OnlineNeuralNetwork::reset(double x0, double u0, double c0) noexcept {
  phi_ = basis(x0);
  In in;
  in << x0, phi_;
  xf_.reset(in);
  uf_.reset(Eigen::Matrix<double, 1, 1>(u0));
  M_.setZero();
  N_.setZero();
  theta_[0] = c0;
  theta_.tail<kNeurons>() = (u0 / phi_.squaredNorm()) * phi_;
  psi_ << 0.0, phi_;
}

void OnlineNeuralNetwork::step(double x, double u_prev) noexcept {
  phi_ = basis(x);
  In in;
  in << x, phi_;
  xf_.step_foh(in);
  uf_.step_zoh(Eigen::Matrix<double, 1, 1>(u_prev));
  psi_[0] = xf_.second_derivative()[0];           // s^2 Q^2 x, eq. (9)
  psi_.tail<kNeurons>() = xf_.value().tail<kNeurons>();  // Q^2 Phi(x)
  const double w = (1.0 - decay_) / (nu_ + psi_.squaredNorm());
  M_ = decay_ * M_ + (w * psi_) * psi_.transpose();        // eq. (10)
  N_ = decay_ * N_ + (w * uf_.value()[0]) * psi_;           // eq. (11)
  theta_ += rho_h_ * (N_ - M_ * theta_);                     // eqs. (15), (17)
}

}  // namespace pealab

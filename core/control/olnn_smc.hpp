#pragma once
#include "control/controller.hpp"
#include "control/filters.hpp"
#include "control/online_neural_network.hpp"

namespace pealab {

/// Online neural-network-based sliding mode control (paper Section 4, eq. (44)):
///   e = x - xd (eq. (27)),  sigma = lambda e + e'  (28)
///   u = -W_hat Phi(x) + c_hat (-lambda e' + xd'') - k_s_hat sign(sigma) - k_sigma sigma   (44)
///        \___ u_nn __/   \______________________ u_smc _______________________________/
///   k_s_hat' = alpha (|sigma| + k_alpha sigma) if |e| > delta, else 0 (dead-zone, eq. (43))
/// with W_hat, c_hat from the OnlineNeuralNetwork (eqs. (8)-(17)) trained on the saturated command
/// (what the DAC applies). e' = v_hat - xd', v_hat = s/(tau_v s+1)^2 x. k_s_hat' is explicit
/// Euler (exact for sigma held over the sample).
class OlnnSmc final : public Controller {
 public:
  enum Param : std::size_t {
    kGamma, kMu, kNu, kRho, kLambda, kKSigma, kKAlpha, kAlpha, kDelta,
    kCHat0, kKs0, kVBandwidth, kUMin, kUMax, kAccelScale, kParamCount
  };
  enum Internal : std::size_t {
    kUNn, kUSmc, kKsHat, kCHat, kWHat1, kSigma = kWHat1 + 8, kUHat, kUF, kInternalCount
  };
  static ParamSchema param_schema() noexcept;
  static std::span<const std::string_view> names() noexcept;

  explicit OlnnSmc(std::span<const double> params) : Controller(params) {}
  std::string_view type() const noexcept override { return "olnn_smc"; }
  ParamSchema schema() const noexcept override { return param_schema(); }
  std::span<const std::string_view> internal_names() const noexcept override { return names(); }
  void reset(double dt, double u_hold) override;
  double step(const Measurement& y, const Setpoint& r) noexcept override;
  std::span<const double> internals() const noexcept override { return internals_; }

  const OnlineNeuralNetwork& network() const noexcept { return nn_; }

 protected:
  void on_params_changed() noexcept override;

 private:
  double dt_ = 0.0, u_prev_ = 0.0, k_s_hat_ = 0.0;
  bool first_ = true;
  OnlineNeuralNetwork nn_;
  LowPass2<1> vel_;
  std::array<double, kInternalCount> internals_{};
};

}  // namespace pealab

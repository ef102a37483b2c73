#pragma once
// The reference PEA stage of ../shared/design/PLANT.md: identified linear dynamics driven through
// Bouc-Wen hysteresis and Kelvin-Voigt creep (a Hammerstein structure, paper Fig. 1 and eq. (1)).
#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "common/param_schema.hpp"
#include "plant/bouc_wen_hysteresis.hpp"

namespace pealab {

/// Continuous-time model (PLANT.md §1), integrated with one RK4 step per sample and ZOH input:
///   m x'' + b x' + k x = k (dp u - w + c) + d,  dp = a/k,  c = dp sum_i g_i (z_i - u),
///   tau_i z_i' = u - z_i,  w: BoucWenHysteresis jumps at each input change.
class PeaStage {
 public:
  /// Parameter indices into the plant schema (the order of `schema()`).
  enum Param : std::size_t {
    kM, kB, kK, kA, kBwA, kBwB, kBwG, kG1, kTau1, kG2, kTau2,
    kUMin, kUMax, kDacBits, kXMin, kXMax, kAdcBits, kNsub, kParamCount
  };
  using Params = std::array<double, kParamCount>;

  /// Name, unit, default, range and help of every plant parameter (PLANT.md defaults).
  static ParamSchema schema() noexcept;
  /// PLANT.md defaults, in schema order.
  static Params default_params() noexcept;

  explicit PeaStage(const Params& p) noexcept;

  /// At rest in equilibrium for the held voltage u (PLANT.md §3): x = dp u, v = 0, w = 0, z_i = u.
  void reset_equilibrium(double u) noexcept;
  /// Applies a new held input u (V): the Bouc-Wen jump for u - u_prev (PLANT.md §2 step 4).
  void apply_input(double u) noexcept;
  /// Integrates one sample of length h with the held input and disturbance d (um/s^2).
  void integrate(double h, double d) noexcept;

  double x() const noexcept { return s_[0]; }
  double v() const noexcept { return s_[1]; }
  double w() const noexcept { return hysteresis_.w(); }
  double z1() const noexcept { return s_[2]; }
  double z2() const noexcept { return s_[3]; }
  double u() const noexcept { return u_; }
  const Params& params() const noexcept { return p_; }
  /// Static gain dp = a/k (um/V).
  double static_gain() const noexcept { return dp_; }

  /// Magnitude of the fastest pole (rad/s) of the linear dynamics and creep.
  static double fastest_pole(const Params& p) noexcept;
  /// RK4 substeps used for a sample of length h: at least `nsub`, and enough that
  /// |lambda_max| h / n <= kMaxPoleStep (RK4 is then accurate; PLANT.md's default has 0.035).
  static int substeps(const Params& p, double h) noexcept;
  static constexpr double kMaxPoleStep = 0.1;

 private:
  using State = Eigen::Vector4d;  // x, v, z1, z2
  State rhs(const State& s, double d) const noexcept;

  Params p_;
  double dp_, inv_m_, inv_tau1_, inv_tau2_;
  int nsub_;
  double fastest_pole_;
  double h_cached_ = 0.0;  // substeps are computed once per sample length
  int n_cached_ = 1;
  BoucWenHysteresis hysteresis_;
  State s_ = State::Zero();
  double u_ = 0.0;
};

}  // namespace pealab

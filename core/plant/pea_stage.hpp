#pragma once
// The reference PEA stage of web/docs/design/plant-and-paper.md: identified linear dynamics driven through
// Bouc-Wen hysteresis and Kelvin-Voigt creep (a Hammerstein structure, paper Fig. 1 and eq. (1)).
#include <Eigen/Core>
#include <array>
#include <cstddef>

#include "common/param_schema.hpp"
#include "plant/bouc_wen_hysteresis.hpp"

namespace pealab {

/// Continuous-time model (plant-and-paper.md §1), integrated with one RK4 step per sample and ZOH input:
///   m x'' + b x' + k x = k (dp u - w + c) + d,  dp = a/k,  c = dp sum_i g_i (z_i - u),
///   tau_i z_i' = u - z_i,  w: BoucWenHysteresis jumps at each input change.
/// Between samples u, w and d are held, so s = [x, v, z1, z2] obeys the linear s' = A s + B q,
/// q = [u, w, d], and RK4 (with its substeps) is one fixed affine map s_{k+1} = Phi s_k + Gamma q_k
/// (Phi = (I + hA + ... + (hA)^4/24)^n, the RK4 stability polynomial, not exp(A h)). `integrate`
/// applies that map, built once per sample length by running the RK4 step on unit vectors: the
/// same RK4 as stepping the ODE, in 28 multiply-adds per sample (results differ by rounding only).
/// It is kept as the increment s_{k+1} = s_k + (D s_k + Gamma q_k), D = Phi - I, as RK4 adds its
/// increment, so a stage at rest stays at rest to rounding.
class PeaStage {
 public:
  /// Parameter indices into the plant schema (the order of `schema()`).
  enum Param : std::size_t {
    kM, kB, kK, kA, kBwA, kBwB, kBwG, kG1, kTau1, kG2, kTau2,
    kUMin, kUMax, kDacBits, kXMin, kXMax, kAdcBits, kNsub, kParamCount
  };
  using Params = std::array<double, kParamCount>;

  /// Name, unit, default, range and help of every plant parameter (plant-and-paper.md §1 defaults).
  static ParamSchema schema() noexcept;
  /// The defaults of plant-and-paper.md §1, in schema order.
  static Params default_params() noexcept;

  explicit PeaStage(const Params& p) noexcept;

  /// At rest in equilibrium for the held voltage u (plant-and-paper.md §3): x = dp u, v = 0, w = 0, z_i = u.
  void reset_equilibrium(double u) noexcept;
  /// Applies a new held input u (V): the Bouc-Wen jump for u - u_prev (plant-and-paper.md §2 step 4).
  void apply_input(double u) noexcept {
    hysteresis_.apply(u - u_);
    u_ = u;
  }
  /// Integrates one sample of length h with the held input and disturbance d (um/s^2): the
  /// precomputed RK4 map (rebuilt when h changes, so a constant h never recomputes it).
  void integrate(double h, double d) noexcept {
    if (h != h_cached_) rebuild(h);  // a stiff plant or a long sample gets more substeps
    s_ += d_ * s_ + g_ * Input(u_, hysteresis_.w(), d);
  }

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
  /// |lambda_max| h / n <= kMaxPoleStep (RK4 is then accurate; the default stage has 0.035).
  static int substeps(const Params& p, double h) noexcept;
  static constexpr double kMaxPoleStep = 0.1;

 private:
  using State = Eigen::Vector4d;  // x, v, z1, z2
  using Input = Eigen::Vector3d;  // u, w, d held over the sample
  /// s' of plant-and-paper.md §1 for held inputs q.
  State rhs(const State& s, const Input& q) const noexcept;
  /// The increment of one classical RK4 step of length h from s under q (plant-and-paper.md §2 step 5).
  State rk4_increment(const State& s, const Input& q, double h) const noexcept;
  /// Builds d_, g_ for a sample of length h_total.
  void build_map(double h_total) noexcept;
  /// Caches the substeps and the map for a new sample length.
  void rebuild(double h_total) noexcept;

  Params p_;
  double dp_, inv_m_, inv_tau1_, inv_tau2_;
  int nsub_;
  double fastest_pole_;
  double h_cached_ = 0.0;  // substeps are computed once per sample length
  int n_cached_ = 1;
  // The sample's RK4 map as an increment: s <- s + (d_ s + g_ q), d_ = Phi - I, g_ = Gamma.
  Eigen::Matrix4d d_ = Eigen::Matrix4d::Zero();
  Eigen::Matrix<double, 4, 3> g_ = Eigen::Matrix<double, 4, 3>::Zero();
  BoucWenHysteresis hysteresis_;
  State s_ = State::Zero();
  double u_ = 0.0;
};

}  // namespace pealab

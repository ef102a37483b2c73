#include "plant/pea_stage.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

namespace {
constexpr std::array<ParamSpec, PeaStage::kParamCount> kSchema{{
    {"m", "-", 1.0, 1e-6, 1e6, "effective mass (normalised; identified model x''+195.2x'+30515x=32064u)"},
    {"b", "1/s", 195.2, 0.0, 1e6, "damping coefficient"},
    {"k", "1/s^2", 30515.0, 1.0, 1e9, "stiffness coefficient"},
    {"a", "um/(V s^2)", 32064.0, 1.0, 1e9, "electromechanical ratio; static gain dp = a/k"},
    {"bw_A", "-", 0.2113, 0.0, 10.0, "Bouc-Wen A (scales the hysteretic part of dp*u)"},
    {"bw_B", "1/V", 2.873, 0.0, 1000.0, "Bouc-Wen B"},
    {"bw_G", "1/V", 1.1585, -1000.0, 1000.0, "Bouc-Wen Gamma"},
    {"creep_g1", "-", 0.01577, 0.0, 0.5, "creep weight of the fast Kelvin-Voigt element"},
    {"creep_tau1", "s", 0.2655, 1e-4, 1e5, "creep time constant of the fast element"},
    {"creep_g2", "-", 0.01209, 0.0, 0.5, "creep weight of the slow Kelvin-Voigt element"},
    {"creep_tau2", "s", 19.63, 1e-4, 1e5, "creep time constant of the slow element"},
    {"u_min", "V", 0.0, -1000.0, 1000.0, "DAC output range, low end"},
    {"u_max", "V", 10.0, -1000.0, 1000.0, "DAC output range, high end"},
    {"dac_bits", "bit", 16.0, 1.0, 32.0, "DAC resolution"},
    {"x_min", "um", 0.0, -1e4, 1e4, "ADC (sensor) range, low end"},
    {"x_max", "um", 20.0, -1e4, 1e4, "ADC (sensor) range, high end"},
    {"adc_bits", "bit", 16.0, 1.0, 32.0, "ADC resolution"},
    {"nsub", "-", 1.0, 1.0, 100.0, "minimum RK4 substeps per sample (1 is accurate to ~1e-8 um at the default stage); more are used when the fastest pole times the substep exceeds 0.1"},
}};
}  // namespace

ParamSchema PeaStage::schema() noexcept { return kSchema; }

PeaStage::Params PeaStage::default_params() noexcept {
  Params p{};
  for (std::size_t i = 0; i < kParamCount; ++i) p[i] = kSchema[i].default_value;
  return p;
}

PeaStage::PeaStage(const Params& p) noexcept
    : p_(p),
      dp_(p[kA] / p[kK]),
      inv_m_(1.0 / p[kM]),
      inv_tau1_(1.0 / p[kTau1]),
      inv_tau2_(1.0 / p[kTau2]),
      nsub_(static_cast<int>(p[kNsub])),
      fastest_pole_(fastest_pole(p)),
      hysteresis_(p[kBwA], p[kBwB], p[kBwG], p[kA] / p[kK]) {
  if (nsub_ < 1) nsub_ = 1;
}

double PeaStage::fastest_pole(const Params& p) noexcept {
  // Roots of m s^2 + b s + k: |lambda| = sqrt(k/m) when complex, (b + sqrt(b^2 - 4mk))/2m when real.
  const double disc = p[kB] * p[kB] - 4.0 * p[kM] * p[kK];
  const double linear = disc < 0.0 ? std::sqrt(p[kK] / p[kM]) : (p[kB] + std::sqrt(disc)) / (2.0 * p[kM]);
  return std::max({linear, 1.0 / p[kTau1], 1.0 / p[kTau2]});
}

int PeaStage::substeps(const Params& p, double h) noexcept {
  const double need = std::ceil(fastest_pole(p) * h / kMaxPoleStep);
  const double n = std::max(p[kNsub], need);
  return n > 1e9 ? 1000000000 : std::max(1, static_cast<int>(n));
}

void PeaStage::reset_equilibrium(double u) noexcept {
  u_ = u;
  s_ << dp_ * u, 0.0, u, u;
  hysteresis_.reset(0.0);
}

PeaStage::State PeaStage::rhs(const State& s, const Input& q) const noexcept {
  const double u = q[0], w = q[1], d = q[2];
  const double c = dp_ * (p_[kG1] * (s[2] - u) + p_[kG2] * (s[3] - u));
  State ds;
  ds[0] = s[1];
  ds[1] = (-p_[kB] * s[1] - p_[kK] * s[0] + p_[kK] * (dp_ * u - w + c) + d) * inv_m_;
  ds[2] = (u - s[2]) * inv_tau1_;
  ds[3] = (u - s[3]) * inv_tau2_;
  return ds;
}

PeaStage::State PeaStage::rk4_increment(const State& s, const Input& q, double h) const noexcept {
  const State k1 = rhs(s, q);
  const State k2 = rhs(s + 0.5 * h * k1, q);
  const State k3 = rhs(s + 0.5 * h * k2, q);
  const State k4 = rhs(s + h * k3, q);
  return (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4);
}

// The RK4 increment is linear in (s, q) because the model is, so its values on unit vectors are
// the substep's increment map [D G] (step: s <- s + D s + G q). Kept as an increment, like the
// RK4 update itself: at rest D s + G q cancels to ~eps |D s| instead of leaving a rounding-level
// drift of Phi s + Gamma q against s (the creep rows' 1 - Phi is ~1e-5). n substeps compose as
// [[I + D, G], [0, I]]^n by squaring, in increment form: (I + E2)(I + E1) - I = E1 + E2 + E2 E1
// (log2 n products; n = 1 for the default stage at 5 kHz).
void PeaStage::build_map(double h_total) noexcept {
  using Aug = Eigen::Matrix<double, 7, 7>;  // increment of the augmented state [s; q]
  const double h = h_total / n_cached_;
  Aug step = Aug::Zero();
  for (int j = 0; j < 4; ++j) step.block<4, 1>(0, j) = rk4_increment(State::Unit(j), Input::Zero(), h);
  for (int j = 0; j < 3; ++j) step.block<4, 1>(0, 4 + j) = rk4_increment(State::Zero(), Input::Unit(j), h);
  const auto compose = [](const Aug& e1, const Aug& e2) -> Aug { return e1 + e2 + e2 * e1; };
  Aug map = Aug::Zero();  // the identity map
  for (long long n = n_cached_; n > 0; n >>= 1) {
    if (n & 1) map = compose(map, step);
    if (n > 1) step = compose(step, step);
  }
  d_ = map.block<4, 4>(0, 0);
  g_ = map.block<4, 3>(0, 4);
}

// Classical RK4 with u, w and d held over the sample (plant-and-paper.md §2 step 5), as its linear map
// (integrate(), inline in the header).
void PeaStage::rebuild(double h_total) noexcept {
  h_cached_ = h_total;
  n_cached_ = substeps(p_, h_total);
  build_map(h_total);
}

}  // namespace pealab

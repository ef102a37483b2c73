#include "control/asmc.hpp"

#include <unsupported/Eigen/MatrixFunctions>

namespace pealab {

namespace {
constexpr std::array<ParamSpec, Asmc::kParamCount> kSchema{{
    {"m_n", "-", 0.001, 1e-9, 1e6, "nominal model Gn: mass (Table 1); enters u_n only"},
    {"b_n", "1/s", 1000.0, 0.0, 1e9, "nominal model Gn: damping (Table 1); enters u_n only"},
    {"k_n", "1/s^2", 20000.0, 0.0, 1e12, "nominal model Gn: stiffness (Table 1); enters u_n only"},
    {"k_p", "1/s^2", 101.0, 0.0, 1e9, "nominal servo position gain K_p (Table 1)"},
    {"k_v", "1/s", 0.644, 0.0, 1e6, "nominal servo velocity gain K_v (Table 1)"},
    {"m_hat", "-", 1.0, 1e-6, 1e6, "estimated mass (identified model, Section 5.1.2)"},
    {"b_hat", "1/s", 195.2, 0.0, 1e6, "estimated damping"},
    {"k_hat", "1/s^2", 30515.0, 0.0, 1e9, "estimated stiffness"},
    {"a_hat", "um/(V s^2)", 32064.0, 1.0, 1e9, "estimated electromechanical ratio"},
    {"lambda2", "1/s", 300.0, 0.0, 1e6, "sliding surface sigma2 = e_p' + lambda2 e_p (Table 1)"},
    {"k_c", "1/s", 0.1, 0.0, 1e9, "linear reaching gain K_c (Table 1)"},
    {"k_s", "um/s^2", 0.01, 0.0, 1e9, "switching gain K_s, initial value when adaptive (Table 1)"},
    {"epsilon", "um/s", 1.0, 1e-9, 1e6, "boundary layer width: sat(sigma2/epsilon); no adaptation inside"},
    {"k_s_rate", "um/s^2/um", 0.0, 0.0, 1e9, "adaptation rate of K_s outside the boundary layer (0: fixed)"},
    {"v_bandwidth_hz", "Hz", 1000.0, 1.0, 2500.0, "velocity estimate s/(s/(2 pi f)+1)^2 x"},
    {"feedforward", "-", 0.0, 0.0, 2.0,
     "0: the paper's (x_n from the nominal servo); 1: x_n = xd, the nominal model inverse on the reference's exact "
     "derivatives; 2: also the inverse of the nominal Bouc-Wen hysteresis (bw_*_hat)",
     true},
    {"bw_a_hat", "-", 0.2113, 0.0, 10.0, "feedforward 2: nominal Bouc-Wen A (PLANT.md's identified stage)"},
    {"bw_b_hat", "1/V", 2.873, 0.0, 1e3, "feedforward 2: nominal Bouc-Wen B"},
    {"bw_g_hat", "1/V", 1.1585, -1e3, 1e3, "feedforward 2: nominal Bouc-Wen Gamma (|G| <= B)"},
    {"u_min", "V", 0.0, -1000.0, 1000.0, "actuator range low end (the input the hysteresis model is driven with)"},
    {"u_max", "V", 10.0, -1000.0, 1000.0, "actuator range high end"},
}};
constexpr std::array<std::string_view, Asmc::kInternalCount> kNames{"x_n", "e_p", "sigma2", "k_s_hat", "u_n",
                                                                    "v_hat", "u_ff"};
constexpr std::array<SignalSpec, Asmc::kInternalCount> kSignals{{
    {"x_n", "um", "", "nominal model position"},
    {"e_p", "um", "", "error to the nominal model e_p = x - x_n"},
    {"sigma2", "um/s", "", "sliding variable sigma2 = e_p' + lambda2 e_p"},
    {"k_s_hat", "um/s^2", "adapt", "adaptive switching gain"},
    {"u_n", "-", "", "nominal servo input u_n, eq. (47)"},
    {"v_hat", "um/s", "", "filtered velocity estimate"},
    {"u_ff", "V", "u", "feedforward part: the nominal model inverse of x_n (+ inverse hysteresis with feedforward 2)"},
}};
// feedforward is searched over its two forms (1, 2); `pealab tune --fix feedforward=0` tunes the
// paper's law.
constexpr std::array<TuneDim, 9> kTuning{{
    {"k_p", 1.0, 1e7, true},
    {"k_v", 0.1, 1e4, true},
    {"lambda2", 1.0, 1e4, true},
    {"k_c", 1e-2, 1e5, true},
    {"k_s", 1e-3, 1e5, true},
    {"epsilon", 1e-3, 1e4, true},
    {"k_s_rate", 1e-3, 1e6, true},
    {"v_bandwidth_hz", 50.0, 2500.0, true},
    {"feedforward", 1.0, 2.0, false},
}};
std::optional<ParamError> validate(std::span<const double> v) {
  if (auto e = check_u_range(v, Asmc::kUMin, Asmc::kUMax)) return e;
  if (std::abs(v[Asmc::kBwGHat]) > v[Asmc::kBwBHat] || (v[Asmc::kBwBHat] == 0.0 && v[Asmc::kBwAHat] > 0.0))
    return ParamError{"bw_g_hat", "|bw_g_hat| must not exceed bw_b_hat, and bw_b_hat must be positive (a bounded "
                                  "hysteresis loop)"};
  return std::nullopt;
}
const ControllerRegistrar kRegistrar{{
    {"asmc", "ASMC", "adaptive sliding mode control with a nominal-model servo (eq. 47, Section 5.1.2)",
     kSchema, kSignals, kTuning, {}, &validate, 2},
    &make_controller_of<Asmc>, "", ""}};  // built in: no plugin file
}  // namespace

ParamSchema Asmc::param_schema() noexcept { return kSchema; }
std::span<const std::string_view> Asmc::names() noexcept { return kNames; }

void Asmc::on_params_changed() noexcept {
  if (dt_ <= 0.0) return;
  // exp of [[A h, B h, 0], [0, 0, 1], [0, 0, 0]] = [[Phi, G0, G1], ...] (FOH of the forcing).
  Eigen::Matrix4d E = Eigen::Matrix4d::Zero();
  E(0, 1) = dt_;
  E(1, 0) = -p(kKp) * dt_;
  E(1, 1) = -p(kKv) * dt_;
  E(1, 2) = dt_;
  E(2, 3) = 1.0;
  const Eigen::Matrix4d X = E.exp();
  phi_n_ = X.topLeftCorner<2, 2>();
  g0_ = X.block<2, 1>(0, 2);
  g1_ = X.block<2, 1>(0, 3);
  vel_.configure(tau_from_hz(p(kVBandwidth)), dt_);
  const double w = hyst_.w();  // a live change keeps the model's state
  hyst_ = BoucWenHysteresis(p(kBwAHat), p(kBwBHat), p(kBwGHat), p(kAHat) / p(kKHat));
  hyst_.reset(w);
}

void Asmc::reset(double dt, double u_hold) {
  dt_ = dt;
  on_params_changed();
  hyst_.reset();
  u_prev_ = u_hold;
  first_ = true;
  k_s_hat_ = p(kKs);
  zn_.setZero();
  f_prev_ = 0.0;
  internals_.fill(0.0);
}

double Asmc::step(const Measurement& y, const Setpoint& r) noexcept {
  const Eigen::Matrix<double, 1, 1> yv(y.x);
  const double f = r.xd_ddot + p(kKv) * r.xd_dot + p(kKp) * r.xd;  // forcing of the nominal loop
  if (first_) {
    vel_.reset(yv);
    zn_ << y.x, 0.0;  // x_n starts where the stage rests
    first_ = false;
  } else {
    vel_.step_foh(yv);
    zn_ = phi_n_ * zn_ + g0_ * f_prev_ + g1_ * (f - f_prev_);
  }
  f_prev_ = f;
  const int ff = static_cast<int>(p(kFeedforward));
  const double x_n = ff >= 1 ? r.xd : zn_[0], xn_dot = ff >= 1 ? r.xd_dot : zn_[1];
  const double xn_ddot = ff >= 1 ? r.xd_ddot : f - p(kKv) * xn_dot - p(kKp) * x_n;
  const double u_n = p(kMN) * xn_ddot + p(kBN) * xn_dot + p(kKN) * x_n;

  const double v = vel_.derivative()[0];
  const double e_p = y.x - x_n, ep_dot = v - xn_dot;
  const double sigma2 = ep_dot + p(kLambda2) * e_p;
  const double s = sigma2 / p(kEpsilon);
  const double sat = s > 1.0 ? 1.0 : (s < -1.0 ? -1.0 : s);
  const double bracket = p(kMHat) * xn_ddot - p(kMHat) * p(kLambda2) * ep_dot + p(kBHat) * v + p(kKHat) * y.x -
                         e_p - p(kKc) * sigma2 - k_s_hat_ * sat;
  double u = bracket / p(kAHat);  // eq. (47)
  double u_hyst = 0.0;
  if (ff >= 2) {  // u = u_47 + w(u)/dp for this sample's input, solved by fixed-point iteration
    const double dp = p(kAHat) / p(kKHat), u0 = u;
    for (int i = 0; i < 4; ++i) {
      BoucWenHysteresis m = hyst_;
      u_hyst = m.apply(clamp_keep_nan(u, p(kUMin), p(kUMax)) - u_prev_) / dp;
      u = u0 + u_hyst;
    }
    const double u_sat = clamp_keep_nan(u, p(kUMin), p(kUMax));
    if (std::isfinite(u_sat)) hyst_.apply(u_sat - u_prev_);
    u_prev_ = u_sat;
  }
  if (std::abs(sigma2) > p(kEpsilon)) k_s_hat_ += dt_ * p(kKsRate) * std::abs(sigma2);

  // The model-inverse part of the bracket: m_hat x_n'' + b_hat x_n' + k_hat x_n over a_hat.
  const double u_ff = (p(kMHat) * xn_ddot + p(kBHat) * xn_dot + p(kKHat) * x_n) / p(kAHat) + u_hyst;
  internals_ = {x_n, e_p, sigma2, k_s_hat_, u_n, v, u_ff};
  return std::isfinite(k_s_hat_) && std::isfinite(zn_[0]) ? u : NAN;
}

}  // namespace pealab

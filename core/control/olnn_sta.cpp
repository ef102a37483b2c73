#include "control/olnn_sta.hpp"

#include <stdexcept>
#include <string>

namespace pealab {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Defaults: the feedback is a PID in sliding form (k_sigma = kd, k_sigma lambda = kp,
// k_sigma lambda_i = ki: 0.1, 2, 5e3) stable on the identified model with a factor 2 of margin
// (Routh for s^3 + (b + a kd) s^2 + (k + a kp) s + a ki: a ki < (b + a kd)(k + a kp)); PID+DOB's
// tuned ki = 1e5 is not stable without its observer, so the defaults are not copied from it; the network starts knowing nothing (c_hat0 = 0) and its
// scales make every neuron O(1) on the paper's 2 um references (a_s: 2 um at 10 Hz has
// |xdd| <= 7.9e3 um/s^2; v_s: |v| <= 126 um/s; x_s: the 2 um amplitude; r: the Bouc-Wen loop
// of the reference stage saturates after ~1/(B+G) = 0.25 V ~ 0.26 um of motion).
constexpr std::array<ParamSpec, OlnnSta::kParamCount> kSchema{{
    {"lambda", "1/s", 20.0, 0.0, 1e6, "sliding surface sigma = e' + lambda e + lambda_i int e (eq. (28) + integral)"},
    {"lambda_i", "1/s^2", 5e4, 0.0, 1e10, "integral term of sigma (0: eq. (28)); with k_sigma the PID's ki/kd"},
    {"k_sigma", "V s/um", 0.1, 0.0, 1e3, "linear gain on sigma (as eq. (44)'s k_sigma)"},
    {"k1", "V/(um/s)^0.5", 1e-3, 0.0, 1e3, "super-twisting gain on |sigma|^(1/2) s(sigma)"},
    {"k2", "V/s", 100.0, 0.0, 1e6, "super-twisting integral gain: z' = -k2 s(sigma)"},
    {"phi", "um/s", 10.0, 0.0, 1e6, "boundary layer: s(sigma) = sat(sigma/phi) (0: sign, the textbook super-twisting)"},
    {"rho", "1/s", 500.0, 0.0, 1e6, "prediction-error learning rate (eq. (17)); stable for rho dt < 2"},
    {"gamma_s", "1/s", 10.0, 0.0, 1e6, "tracking-error (feedback-error) learning rate: Theta' += gamma_s Y_d u_fb/(1 + |Y_d|^2)"},
    {"mu", "1/s", 10.0, 0.0, 1e4, "bandwidth of the regressor filters M, N (eqs. (10)-(11))"},
    {"nu", "-", 0.01, 1e-9, 1e6, "normalisation nu + Psi^T Psi (eqs. (10)-(11)); Psi is O(1) by its scales"},
    {"gamma", "s", 1.0 / (2.0 * kPi * 100.0), 1e-5, 1.0, "Q = 1/(gamma s + 1) of the prediction regressor (eqs. (8)-(9))"},
    {"accel_scale", "um/s^2", 1e4, 1e-6, 1e9, "a_s: inertia neuron xdd/a_s (2 um at 10 Hz: |xdd| <= 7.9e3)"},
    {"v_scale", "um/s", 100.0, 1e-6, 1e9, "v_s: damping neuron v/v_s (2 um at 10 Hz: |v| <= 126)"},
    {"x_scale", "um", 2.0, 1e-6, 1e6, "x_s: stiffness and creep neurons (x - x0)/x_s, q/x_s"},
    {"hyst_width", "um", 0.25, 1e-6, 1e3, "r: hysteretic neuron h' = v - |v| h/r saturates at +-r after ~r of motion"},
    {"creep_tau", "s", 0.25, 1e-4, 1e4, "tau_c: creep neuron q = x - x/(tau_c s + 1)"},
    {"c_hat0", "V s^2/um", 0.0, -1.0, 1.0, "initial estimate of m/a (0: no model knowledge)"},
    {"k_dob", "-", 1.0, 0.0, 1.0,
     "share of the network's disturbance estimate d_hat = Theta_hat Psi - u_f fed back (0: off; a DOB on the learnt model)"},
    {"v_bandwidth_hz", "Hz", 1000.0, 1.0, 2500.0, "velocity estimates s/(s/(2 pi f)+1)^2 of e (for e') and of x (for v)"},
    {"u_min", "V", 0.0, -1000.0, 1000.0, "actuator range low end (anti-windup; the network learns the saturated input)"},
    {"u_max", "V", 10.0, -1000.0, 1000.0, "actuator range high end"},
}};
constexpr std::array<std::string_view, OlnnSta::kInternalCount> kNames{
    "u_ff", "u_fb", "z", "sigma", "c_hat", "theta_1", "theta_2", "theta_3", "theta_4", "theta_5", "theta_6", "u_hat", "u_f", "h_d", "d_hat"};
constexpr std::array<SignalSpec, OlnnSta::kInternalCount> kSignals{{
    {"u_ff", "V", "u", "network feedforward Theta_hat Y_d on the reference"},
    {"u_fb", "V", "u", "super-twisting sliding-mode feedback"},
    {"z", "V", "adapt", "super-twisting integral state, z' = -k2 s(sigma)"},
    {"sigma", "um/s", "", "integral sliding variable e' + lambda e + lambda_i int e"},
    {"c_hat", "V s^2/um", "adapt", "inertia weight / a_s: the estimate of m/a", true},
    {"theta_1", "V", "adapt", "bias weight (offset; takes over the step disturbance)"},
    {"theta_2", "V", "", "stiffness weight, per x_s of displacement"},
    {"theta_3", "V", "", "damping weight, per v_s of velocity"},
    {"theta_4", "V", "", "hysteretic neuron weight"},
    {"theta_5", "V", "", "creep neuron weight"},
    {"theta_6", "V", "", "weight of the 4x wider hysteretic neuron"},
    {"u_hat", "V", "", "network prediction Theta_hat Psi of the filtered input"},
    {"u_f", "V", "", "filtered applied input Q^2 u"},
    {"h_d", "um", "", "hysteretic neuron on the reference"},
    {"d_hat", "V", "u", "disturbance estimate Theta_hat Psi - u_f (the network's prediction error)"},
}};
constexpr std::array<TuneDim, 13> kTuning{{
    {"k_dob", 0.0, 1.0, false},
    {"gamma", 1.0 / (2.0 * kPi * 2000.0), 1.0 / (2.0 * kPi * 10.0), true},  // also the observer's bandwidth
    {"lambda", 0.1, 1e4, true},
    {"lambda_i", 1.0, 1e8, true},
    {"k_sigma", 1e-4, 1.0, true},
    {"k1", 1e-6, 1.0, true},
    {"k2", 1e-3, 1e4, true},
    {"phi", 1e-3, 1e3, true},
    {"rho", 1.0, 9000.0, true},  // Euler stability: rho dt < 2 at 5 kHz
    {"gamma_s", 1e-3, 1e3, true},
    {"mu", 1e-2, 100.0, true},
    {"hyst_width", 0.01, 2.0, true},
    {"v_bandwidth_hz", 50.0, 2500.0, true},
}};
std::optional<ParamError> validate(std::span<const double> v) { return check_u_range(v, OlnnSta::kUMin, OlnnSta::kUMax); }
const ControllerRegistrar kRegistrar{{
    {"olnn_sta", "OLNN-STA",
     "pealab's own: composite-learning online network (prediction + tracking error, velocity, hysteretic and creep "
     "neurons) + super-twisting integral sliding mode",
     kSchema, kSignals, kTuning, {}, &validate, 5},
    &make_controller_of<OlnnSta>, "", ""}};  // built in: no plugin file
}  // namespace

ParamSchema OlnnSta::param_schema() noexcept { return kSchema; }
std::span<const std::string_view> OlnnSta::names() noexcept { return kNames; }

OlnnSta::OlnnSta(std::span<const double> params) : Controller(params) {
  auto fail = [](std::string_view field, const std::string& why) {
    throw std::invalid_argument("controller.params." + std::string(field) + ": " + why);
  };
  if (params.size() != kParamCount)
    fail("", "expected " + std::to_string(kParamCount) + " values, got " + std::to_string(params.size()));
  for (std::size_t i = 0; i < kParamCount; ++i)
    if (!param_in_range(kSchema[i], params[i])) fail(kSchema[i].name, "out of range " + describe_range(kSchema[i]));
  if (auto e = validate(params)) fail(e->field, e->message);
}

void OlnnSta::on_params_changed() noexcept {
  if (dt_ <= 0.0) return;
  c_.decay = std::exp(-p(kMu) * dt_);
  c_.creep = -std::expm1(-dt_ / p(kCreepTau));
  c_.inv_as = 1.0 / p(kAccelScale);
  c_.inv_vs = 1.0 / p(kVScale);
  c_.inv_xs = 1.0 / p(kXScale);
  c_.inv_r = 1.0 / p(kHystWidth);
  vel_.configure(tau_from_hz(p(kVBandwidth)), dt_);
  vel_e_.configure(tau_from_hz(p(kVBandwidth)), dt_);
  qx_.configure(p(kGamma), dt_);
  qu_.configure(p(kGamma), dt_);
  qf_.configure(p(kGamma), dt_);
}

void OlnnSta::reset(double dt, double u_hold) {
  dt_ = dt;
  on_params_changed();
  u_prev_ = u_hold;
  first_ = true;
  internals_.fill(0.0);
}

Eigen::Matrix<double, OlnnSta::kN - 1, 1> OlnnSta::features(double x, double v, const Eigen::Array2d& h,
                                                            double q) const noexcept {
  Eigen::Matrix<double, kN - 1, 1> f;
  f << 1.0, (x - x0_) * c_.inv_xs, v * c_.inv_vs, h[0] * c_.inv_r, q * c_.inv_xs, h[1] * (c_.inv_r / kWide);
  return f;
}

Eigen::Array2d OlnnSta::duhem(const Eigen::Array2d& h, double v) const noexcept {
  // dh/dt = v - |v| h/r_i: for v held, h relaxes to r_i sign(v) with rate |v|/r_i (exact).
  if (v == 0.0) return h;
  const double r = v > 0.0 ? p(kHystWidth) : -p(kHystWidth);
  const Eigen::Array2d h_inf(r, kWide * r);
  const double a = std::abs(v) * dt_ * c_.inv_r;
  return h_inf + (h - h_inf) * Eigen::Array2d(std::exp(-a), std::exp(-a / kWide));
}

double OlnnSta::step(const Measurement& y, const Setpoint& r) noexcept {
  const Eigen::Matrix<double, 1, 1> yv(y.x), uv(u_prev_), ev(y.x - r.xd);
  Vec psi;
  if (first_) {  // bumpless: filters at rest where the stage rests, u_ff = u_hold
    x0_ = y.x;
    vel_.reset(yv);
    vel_e_.reset(ev);
    qx_.reset(yv);
    qu_.reset(uv);
    h_m_.setZero();
    h_d_.setZero();
    lp_m_ = y.x;
    lp_d_ = r.xd;
    qf_.reset(features(y.x, 0.0, h_m_, 0.0));
    M_.setZero();
    N_.setZero();
    theta_.setZero();
    theta_[0] = p(kCHat0) * p(kAccelScale);
    theta_[1] = u_prev_;
    e_int_ = z_ = 0.0;
    psi << 0.0, qf_.value();
    first_ = false;
  } else {
    vel_.step_foh(yv);
    vel_e_.step_foh(ev);
    qx_.step_foh(yv);
    qu_.step_zoh(uv);
    const double v = vel_.derivative()[0];
    h_m_ = duhem(h_m_, v);
    lp_m_ += c_.creep * (y.x - lp_m_);
    qf_.step_foh(features(y.x, v, h_m_, y.x - lp_m_));
    // Prediction-error regressors, eqs. (10)-(11): Psi = Q^2 Y(y), u_f = Q^2 u (exact per sample).
    psi << qx_.second_derivative()[0] * c_.inv_as, qf_.value();
    const double w = (1.0 - c_.decay) / (p(kNu) + psi.squaredNorm());
    M_ = c_.decay * M_ + (w * psi) * psi.transpose();
    N_ = c_.decay * N_ + (w * qu_.value()[0]) * psi;
    h_d_ = duhem(h_d_, r.xd_dot);
    lp_d_ += c_.creep * (r.xd - lp_d_);
  }
  // Desired compensation: the regressor on the reference.
  Vec yd;
  yd << r.xd_ddot * c_.inv_as, features(r.xd, r.xd_dot, h_d_, r.xd - lp_d_);
  const double u_ff = theta_.dot(yd);

  const double e = y.x - r.xd;  // eq. (27)
  const double e_dot = vel_e_.derivative()[0];  // s/(tau_v s + 1)^2 e: no lag bias from xd'
  const double sigma = e_dot + p(kLambda) * e + p(kLambdaI) * e_int_;
  const double s = p(kPhi) > 0.0 ? std::clamp(sigma / p(kPhi), -1.0, 1.0)
                                 : static_cast<double>((sigma > 0.0) - (sigma < 0.0));
  const double u_fb = -p(kKSigma) * sigma - p(kK1) * std::sqrt(std::abs(sigma)) * s + z_;
  const double u_hat = theta_.dot(psi);
  const double d_hat = u_hat - qu_.value()[0];
  const double u = u_ff + u_fb - p(kKDob) * d_hat;

  // Updates for the next sample. Anti-windup: int e and z stop while the command saturates in
  // the direction they push (int e pushes u by -k_sigma lambda_i e, z by -k2 s).
  const bool hi = u > p(kUMax), lo = u < p(kUMin);
  if (!(hi && e < 0.0) && !(lo && e > 0.0)) e_int_ += dt_ * e;
  if (!(hi && s < 0.0) && !(lo && s > 0.0)) z_ -= dt_ * p(kK2) * s;
  // Composite learning: prediction error (eq. (17)) + tracking error (feedback-error learning).
  // While saturated the feedback's effort is not what the stage got: no tracking-error step.
  Vec dtheta = p(kRho) * (N_ - M_ * theta_);
  if (!hi && !lo) dtheta += (p(kGammaS) * u_fb / (1.0 + yd.squaredNorm())) * yd;
  theta_ += dt_ * dtheta;

  u_prev_ = clamp_keep_nan(u, p(kUMin), p(kUMax));
  internals_[kUFf] = u_ff;
  internals_[kUFb] = u_fb;
  internals_[kZ] = z_;
  internals_[kSigma] = sigma;
  internals_[kCHat] = c_hat();
  for (int i = 1; i < kN; ++i) internals_[kTheta1 + i - 1] = theta_[i];
  internals_[kUHat] = u_hat;
  internals_[kDHat] = d_hat;
  internals_[kUF] = qu_.value()[0];
  internals_[kHD] = h_d_[0];
  return std::isfinite(theta_.sum()) && std::isfinite(z_) && std::isfinite(e_int_) ? u : NAN;
}

}  // namespace pealab

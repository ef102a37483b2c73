#include "control/pid_dob.hpp"

namespace pealab {

namespace {
constexpr std::array<ParamSpec, PidDob::kParamCount> kSchema{{
    {"kp", "V/um", 0.644, 0.0, 1e4, "proportional gain (Table 1; 'pidtune' on the identified model)"},
    {"ki", "V/(um s)", 101.0, 0.0, 1e8, "integral gain (Table 1)"},
    {"kd", "V s/um", 0.0, 0.0, 10.0, "derivative gain (Table 1: 0)"},
    {"q_bandwidth_hz", "Hz", 100.0, 0.1, 2000.0,
     "DOB Q-filter corner, Q = 1/(s/(2 pi f) + 1)^2 (Table 1: gamma_1 = 1/(2 pi 100))"},
    {"m_hat", "-", 1.0, 1e-6, 1e6, "nominal model Gn: mass (identified model, Section 5.1.2)"},
    {"b_hat", "1/s", 195.2, 0.0, 1e6, "nominal model Gn: damping"},
    {"k_hat", "1/s^2", 30515.0, 0.0, 1e9, "nominal model Gn: stiffness"},
    {"a_hat", "um/(V s^2)", 32064.0, 1.0, 1e9, "nominal model Gn: electromechanical ratio"},
    {"v_bandwidth_hz", "Hz", 1000.0, 1.0, 2500.0, "velocity estimate s/(s/(2 pi f)+1)^2 x (used by kd only)"},
    {"u_min", "V", 0.0, -1000.0, 1000.0, "actuator range low end (anti-windup, DOB input)"},
    {"u_max", "V", 10.0, -1000.0, 1000.0, "actuator range high end (anti-windup, DOB input)"},
    {"feedforward", "-", 0.0, 0.0, 2.0,
     "0: none (the paper); 1: nominal model inverse (m_hat xd'' + b_hat xd' + k_hat xd)/a_hat on the reference's exact "
     "derivatives; 2: also the inverse of the nominal Bouc-Wen hysteresis (bw_*_hat)",
     true},
    {"bw_a_hat", "-", 0.2113, 0.0, 10.0, "feedforward 2: nominal Bouc-Wen A (PLANT.md's identified stage)"},
    {"bw_b_hat", "1/V", 2.873, 0.0, 1e3, "feedforward 2: nominal Bouc-Wen B"},
    {"bw_g_hat", "1/V", 1.1585, -1e3, 1e3, "feedforward 2: nominal Bouc-Wen Gamma (|G| <= B)"},
}};
constexpr std::array<std::string_view, PidDob::kInternalCount> kNames{"u_pid", "d_hat", "e_int", "v_hat", "u_ff"};

constexpr std::array<SignalSpec, PidDob::kInternalCount> kSignals{{
    {"u_pid", "V", "", "PID part of the command, eq. (46)"},
    {"d_hat", "V", "", "input-referred disturbance estimate Q Gn^-1 y - Q u, eq. (45)"},
    {"e_int", "V", "", "integrator state (with anti-windup clamp)"},
    {"v_hat", "um/s", "", "filtered velocity estimate"},
    {"u_ff", "V", "u", "feedforward: nominal model inverse of the reference (+ inverse hysteresis with feedforward 2)"},
}};
// Ranges: wide enough to hold every sensible gain of these loops on a stage with
// a ~ 3e4 um/(V s^2) at 5 kHz, bounded where a gain beyond would be unstable for sure.
// feedforward is searched over its two forms (1, 2); `pealab tune --fix feedforward=0` tunes the
// paper's one-degree-of-freedom loop.
constexpr std::array<TuneDim, 6> kTuning{{
    {"kp", 1e-3, 100.0, true},
    {"ki", 1.0, 1e6, true},
    {"kd", 1e-7, 0.1, true},
    {"q_bandwidth_hz", 10.0, 1000.0, true},
    {"v_bandwidth_hz", 50.0, 2500.0, true},
    {"feedforward", 1.0, 2.0, false},
}};
std::optional<ParamError> validate(std::span<const double> v) {
  if (auto e = check_u_range(v, PidDob::kUMin, PidDob::kUMax)) return e;
  if (std::abs(v[PidDob::kBwGHat]) > v[PidDob::kBwBHat] || (v[PidDob::kBwBHat] == 0.0 && v[PidDob::kBwAHat] > 0.0))
    return ParamError{"bw_g_hat", "|bw_g_hat| must not exceed bw_b_hat, and bw_b_hat must be positive (a bounded "
                                  "hysteresis loop)"};
  return std::nullopt;
}

const ControllerRegistrar kRegistrar{{
    {"pid_dob", "PID+DOB", "PID (eq. 46) with a disturbance observer on the identified model (eq. 45, Section 5.1.1)",
     kSchema, kSignals, kTuning, {}, &validate, 1},
    &make_controller_of<PidDob>, "", ""}};  // built in: no plugin file
}  // namespace

ParamSchema PidDob::param_schema() noexcept { return kSchema; }
std::span<const std::string_view> PidDob::names() noexcept { return kNames; }

void PidDob::on_params_changed() noexcept {
  if (dt_ <= 0.0) return;
  q_y_.configure(tau_from_hz(p(kQBandwidth)), dt_);
  q_u_.configure(tau_from_hz(p(kQBandwidth)), dt_);
  vel_.configure(tau_from_hz(p(kVBandwidth)), dt_);
  const double w = hyst_.w();  // a live change keeps the model's state
  hyst_ = BoucWenHysteresis(p(kBwAHat), p(kBwBHat), p(kBwGHat), p(kAHat) / p(kKHat));
  hyst_.reset(w);
}

void PidDob::reset(double dt, double u_hold) {
  dt_ = dt;
  on_params_changed();
  hyst_.reset();  // virgin at the held voltage, as the stage (PLANT.md §3)
  u_prev_ = u_hold;
  integral_ = 0.0;
  first_ = true;
  internals_.fill(0.0);
}

double PidDob::step(const Measurement& y, const Setpoint& r) noexcept {
  // The hysteresis the nominal model says the last applied input left (feedforward 2): the DOB's
  // model input is what the linear part got, u - w_hat/dp_hat.
  const int ff = static_cast<int>(p(kFeedforward));
  const double dp = p(kAHat) / p(kKHat);
  const double w_applied = ff >= 2 ? hyst_.w() : 0.0;
  const Eigen::Matrix<double, 1, 1> yv(y.x), uv(u_prev_ - w_applied / dp);
  if (first_) {  // filters start at rest on the first sample: no start-up kick in d_hat
    q_y_.reset(yv);
    q_u_.reset(uv);
    vel_.reset(yv);
  } else {
    q_y_.step_foh(yv);
    q_u_.step_zoh(uv);
    vel_.step_foh(yv);
  }
  // d_hat = Q Gn^-1 y - Q u (eq. (45)): the input-referred disturbance within Q's bandwidth.
  const double yf = q_y_.value()[0], yf1 = q_y_.derivative()[0], yf2 = q_y_.second_derivative()[0];
  const double d_hat = (p(kMHat) * yf2 + p(kBHat) * yf1 + p(kKHat) * yf) / p(kAHat) - q_u_.value()[0];

  const double e = r.xd - y.x;
  const double e_dot = r.xd_dot - vel_.derivative()[0];
  const double u_pd = p(kKp) * e + p(kKd) * e_dot;
  // Feedforward: the nominal model's inverse on the reference (exact derivatives).
  const double u_lin = ff >= 1 ? (p(kMHat) * r.xd_ddot + p(kBHat) * r.xd_dot + p(kKHat) * r.xd) / p(kAHat) : 0.0;
  if (first_) {  // bumpless start: the integrator starts at what holds the stage where it rests
    integral_ = u_prev_ + d_hat - u_pd - u_lin - w_applied / dp;
    first_ = false;
  }
  // Integrate (Euler) unless the command already saturates in the direction e pushes it.
  auto with_hysteresis = [&](double u0) {  // u = u0 + w(u)/dp for this sample's input, solved
    if (ff < 2) return u0;
    double u = u0 + w_applied / dp;
    for (int i = 0; i < 3; ++i) {
      BoucWenHysteresis m = hyst_;
      u = u0 + m.apply(clamp_keep_nan(u, p(kUMin), p(kUMax)) - u_prev_) / dp;
    }
    return u;
  };
  const double u_try = with_hysteresis(u_pd + integral_ + p(kKi) * e * dt_ - d_hat + u_lin);
  const bool push_hi = u_try > p(kUMax) && e > 0.0, push_lo = u_try < p(kUMin) && e < 0.0;
  if (!push_hi && !push_lo) integral_ += p(kKi) * e * dt_;
  const double u_pid = u_pd + integral_;
  const double u = with_hysteresis(u_pid - d_hat + u_lin);  // eq. (46) (+ feedforward)

  const double u_sat = clamp_keep_nan(u, p(kUMin), p(kUMax));  // what the DAC will apply
  if (ff >= 2 && std::isfinite(u_sat)) hyst_.apply(u_sat - u_prev_);
  u_prev_ = u_sat;
  internals_ = {u_pid, d_hat, integral_, vel_.derivative()[0], u - (u_pid - d_hat)};
  return std::isfinite(integral_) ? u : NAN;
}

}  // namespace pealab

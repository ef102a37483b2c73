// The loop measured from data against the exact discrete loop of PID+DOB on the linear stage
// (no hysteresis, no creep, no quantisation): S, T and PS (probe at u) and S, T and KS (probe at
// y) within 0.5 dB and 3 degrees on every valid bin, with and without a sample of command delay;
// and the margins of a known loop.
//
// The exact loop is written out from the controller's equations (core/control/pid_dob.hpp), not
// from its code: every filter is discretised here from its continuous state space by a matrix
// exponential (first-order hold for functions of y, zero-order hold for the held command), the
// stage by the ZOH of a/(m s^2 + b s + k). With u = -K y (+ probe),
//   K = (C + D_y) / (1 - Q_u),  C = kp + kd V + ki h z/(z - 1),
//   D_y = (m F'' + b F' + k F)/a (the DOB's Q Gn^-1 y),  Q_u = the DOB's Q on the last command,
//   L = K z^-d P,  S = 1/(1 + L),  T = L/(1 + L),  PS = P S (the probe at u reaches the stage
//   without the command's delay),  KS = z^-d K S (the applied input is the delayed command).
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <complex>
#include <numbers>
#include <unsupported/Eigen/MatrixFunctions>

#include "control/pid_dob.hpp"
#include "experiment/experiment.hpp"
#include "experiment/loop_probe.hpp"
#include "signal/loop_response.hpp"

namespace pealab {
namespace {

using cd = std::complex<double>;
constexpr double kPi = std::numbers::pi;

// FOH (G1 != 0) or ZOH discretisation of x' = A x + B u over h: x+ = Phi x + G0 u + G1 (u+ - u).
struct Discrete {
  Eigen::MatrixXd phi, g0, g1;
};
Discrete discretise(const Eigen::MatrixXd& A, const Eigen::MatrixXd& B, double h) {
  const auto n = A.rows();
  Eigen::MatrixXd E = Eigen::MatrixXd::Zero(n + 2, n + 2);
  E.topLeftCorner(n, n) = A * h;
  E.block(0, n, n, 1) = B * h;
  E(n, n + 1) = 1.0;
  const Eigen::MatrixXd X = E.exp();
  return {X.topLeftCorner(n, n), X.block(0, n, n, 1), X.block(0, n + 1, n, 1)};
}

// (zI - Phi)^-1 applied to a column.
Eigen::VectorXcd resolvent(const Eigen::MatrixXd& phi, cd z, const Eigen::VectorXcd& b) {
  const Eigen::MatrixXcd M = z * Eigen::MatrixXcd::Identity(phi.rows(), phi.cols()) - phi.cast<cd>();
  return M.partialPivLu().solve(b);
}

// The critically damped 1/(tau s + 1)^2 filter as a state space [p, p'].
void lowpass2(double tau, Eigen::MatrixXd& A, Eigen::MatrixXd& B) {
  A.resize(2, 2);
  A << 0.0, 1.0, -1.0 / (tau * tau), -2.0 / tau;
  B.resize(2, 1);
  B << 0.0, 1.0 / (tau * tau);
}

struct Gains {
  double kp, ki, kd, q_hz, v_hz;
};

struct ExactLoop {
  cd S, T, PS, KS, L;
};

ExactLoop exact(const Gains& g, const PeaStage::Params& p, double h, double f, int delay) {
  const cd z = std::polar(1.0, 2.0 * kPi * f * h);
  const double m = p[PeaStage::kM], b = p[PeaStage::kB], k = p[PeaStage::kK], a = p[PeaStage::kA];
  // The stage (ZOH): x'' = (a u - b x' - k x)/m.
  Eigen::MatrixXd A(2, 2), B(2, 1);
  A << 0.0, 1.0, -k / m, -b / m;
  B << 0.0, a / m;
  const auto st = discretise(A, B, h);
  const cd P = resolvent(st.phi, z, st.g0.cast<cd>())(0), Zd = std::pow(z, -delay);
  // FOH filters of y: Q (the DOB's, tau_q) and the velocity filter (tau_v); outputs per unit y.
  auto foh = [&](double tau, cd& F, cd& F1, cd& F2) {
    Eigen::MatrixXd Af, Bf;
    lowpass2(tau, Af, Bf);
    const auto d = discretise(Af, Bf, h);
    const Eigen::VectorXcd s = resolvent(d.phi, z, (d.g0.cast<cd>() + d.g1.cast<cd>() * (z - 1.0)));
    F = s(0);
    F1 = s(1);
    F2 = (1.0 - F - 2.0 * tau * F1) / (tau * tau);  // p'' = (in - p - 2 tau p')/tau^2
  };
  const double tq = 1.0 / (2.0 * kPi * g.q_hz), tv = 1.0 / (2.0 * kPi * g.v_hz);
  cd F, F1, F2, V, V1, V2;
  foh(tq, F, F1, F2);
  foh(tv, V, V1, V2);
  // The DOB's Q on the last command (ZOH of u_{k-1}, the state updated at sample k).
  Eigen::MatrixXd Aq, Bq;
  lowpass2(tq, Aq, Bq);
  const auto dq = discretise(Aq, Bq, h);
  const cd Qu = resolvent(dq.phi, z, dq.g0.cast<cd>())(0);
  const cd C = g.kp + g.kd * V1 + g.ki * h * z / (z - 1.0);
  const cd Dy = (m * F2 + b * F1 + k * F) / a;
  const cd K = (C + Dy) / (1.0 - Qu);
  ExactLoop e;
  e.L = K * Zd * P;
  e.S = 1.0 / (1.0 + e.L);
  e.T = e.L * e.S;
  e.PS = P * e.S;       // the probe at u enters after the delay (experiment/probe.hpp)
  e.KS = Zd * K * e.S;  // the applied u, i.e. the delayed command
  return e;
}

ExperimentConfig linear_pid_dob(const Gains& g, ExcitationConfig::At at, int delay) {
  ExperimentConfig c = loop_probe_config();
  c.settle = 0.5;
  c.backend.quantize = false;
  c.backend.delay_samples = delay;
  auto& p = c.backend.plant;
  p[PeaStage::kBwA] = 0.0;  // linear: no hysteresis, no creep
  p[PeaStage::kG1] = 0.0;
  p[PeaStage::kG2] = 0.0;
  c.excitation.at = at;
  if (at == ExcitationConfig::At::kY)  // 2 nm rms at the output: the same order of loop motion
    for (auto& t : c.excitation.signal.tones) t.amplitude *= 0.1;
  c.controller.type = "pid_dob";
  auto params = default_params(*find_controller("pid_dob"));
  params[PidDob::kKp] = g.kp;
  params[PidDob::kKi] = g.ki;
  params[PidDob::kKd] = g.kd;
  params[PidDob::kQBandwidth] = g.q_hz;
  params[PidDob::kVBandwidth] = g.v_hz;
  c.controller.params = params;
  return c;
}

double db(cd v) { return 20.0 * std::log10(std::abs(v)); }
double deg_diff(cd a, cd b) { return std::abs(std::arg(a / b)) * 180.0 / kPi; }

void check_against_exact(const Gains& g, ExcitationConfig::At at, int delay) {
  const auto cfg = linear_pid_dob(g, at, delay);
  Experiment exp(cfg);
  ASSERT_EQ(exp.run(), RunStatus::kCompleted);
  const auto a = exp.loop_response();
  ASSERT_TRUE(a);
  EXPECT_EQ(a->window.periods, 10u);
  const auto& loop = a->loop;
  EXPECT_EQ(loop.third_name, at == ExcitationConfig::At::kU ? "PS" : "KS");
  std::size_t checked = 0;
  double worst_db = 0.0, worst_deg = 0.0;
  for (std::size_t i = 0; i < loop.s.f.size(); ++i) {
    // Every bin the probe excites (5 Hz .. 2.4 kHz) is valid; the unexcited ones above are not.
    ASSERT_EQ(loop.s.valid[i], loop.s.f[i] <= 2400.0 + 1e-9) << loop.s.f[i];
    if (!loop.s.valid[i]) continue;
    const auto e = exact(g, cfg.backend.plant, cfg.dt, loop.s.f[i], delay);
    const cd third = at == ExcitationConfig::At::kU ? e.PS : e.KS;
    for (const auto& [meas, ex] : {std::pair{loop.s.h[i], e.S}, std::pair{loop.t.h[i], e.T}, std::pair{loop.third.h[i], third}}) {
      worst_db = std::max(worst_db, std::abs(db(meas) - db(ex)));
      worst_deg = std::max(worst_deg, deg_diff(meas, ex));
    }
    ++checked;
  }
  EXPECT_EQ(checked, 480u);
  EXPECT_LT(worst_db, 0.5);
  EXPECT_LT(worst_deg, 3.0);
  // Margins: Ms from the grid against the exact |S| on the same grid.
  double ms = 0.0;
  for (std::size_t i = 0; i < loop.s.f.size(); ++i)
    if (loop.s.valid[i]) ms = std::max(ms, db(exact(g, cfg.backend.plant, cfg.dt, loop.s.f[i], delay).S));
  EXPECT_NEAR(loop.margins.ms_db, ms, 0.5);
  std::printf("probe at %s, delay %d: worst |S|,|T|,|%s| error %.2e dB, %.2e deg over %zu bins; Ms %.3f dB (exact %.3f)\n",
              to_string(at), delay, loop.third_name.c_str(), worst_db, worst_deg, checked, loop.margins.ms_db, ms);
}

// A PID+DOB of the order of the tuned ones: crossover of a few hundred Hz, Ms well above 6 dB.
constexpr Gains kAggressive{19.5, 1.46e5, 0.1, 10.5, 961.0};
constexpr Gains kMild{0.644, 101.0, 0.0, 100.0, 1000.0};  // Table 1: crossover near 23 Hz

TEST(LoopResponse, ProbeAtUMatchesTheExactDiscreteLoopOfPidDob) {
  check_against_exact(kAggressive, ExcitationConfig::At::kU, 0);
  check_against_exact(kMild, ExcitationConfig::At::kU, 0);
}

TEST(LoopResponse, ProbeAtYMatchesTheExactDiscreteLoopOfPidDob) {
  check_against_exact(kAggressive, ExcitationConfig::At::kY, 0);
}

TEST(LoopResponse, ACommandDelayIsPartOfTheMeasuredLoop) {
  check_against_exact(kMild, ExcitationConfig::At::kU, 1);
  check_against_exact(kMild, ExcitationConfig::At::kY, 1);
}

// The margins of L = k/(s (s/w + 1)^2)-like samples: a loop with a known crossover and phase.
TEST(LoopResponse, MarginsOfAKnownLoop) {
  FrequencyResponse s, t;
  const double kc = 100.0;  // L(jw) = (wc/jw) e^{-jw tau}: |L| = 1 at wc, phase -90 - w tau
  const double tau = 1e-3;
  for (int i = 1; i <= 400; ++i) {
    const double f = 2.0 * i;
    const double w = 2.0 * kPi * f;
    const cd L = (2.0 * kPi * kc / (cd(0.0, w))) * std::polar(1.0, -w * tau);
    s.f.push_back(f);
    t.f.push_back(f);
    s.h.push_back(1.0 / (1.0 + L));
    t.h.push_back(L / (1.0 + L));
    for (auto* r : {&s, &t}) {
      r->input_psd.push_back(1.0);
      r->averages.push_back(10);
      r->coherence.push_back(1.0);
    }
  }
  finish_response(s);
  finish_response(t);
  const auto m = loop_margins(s, t);
  EXPECT_NEAR(m.f_crossover, kc, 0.5);
  EXPECT_NEAR(m.pm_deg, 90.0 - 360.0 * kc * tau, 0.5);  // 90 - 36 = 54 deg
  // Phase crossover: 90 + 360 f tau = 180 -> f = 250 Hz, |L| = 100/250: GM = 20 log10(2.5).
  EXPECT_NEAR(m.f_gm, 250.0, 1.0);
  EXPECT_NEAR(m.gm_db, 20.0 * std::log10(2.5), 0.05);
  double ms = 0.0;
  for (const auto& h : s.h) ms = std::max(ms, db(h));
  EXPECT_DOUBLE_EQ(m.ms_db, ms);
  // Invalid bins do not count: hide the peak and Ms drops.
  FrequencyResponse s2 = s;
  for (std::size_t i = 0; i < s2.f.size(); ++i)
    if (db(s2.h[i]) > ms - 1.0) s2.averages[i] = 1;
  finish_response(s2);
  EXPECT_LT(loop_margins(s2, t).ms_db, ms - 0.9);
}

}  // namespace
}  // namespace pealab

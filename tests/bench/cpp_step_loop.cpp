// The Numba reference loop of tests/bench/numba_step_loop.py (`closed_loop`, scalar form),
// transliterated line by line to C++: the same OLNN-SMC closed loop with the same operations in
// the same order, so its trace is the Numba loop's bit for bit (step_loop_vs_numba.py --cpp
// checks it). It shows what a plain compiled loop of the same equations costs, beside pealab's
// step loop (built for the x86-64 baseline without contraction, as pealab is) and, as the
// `cpp_step_loop_fastmath` target, with -O3 -march=native -ffast-math.
//
//   cpp_step_loop PARAMS TRACE_OUT [repeats]
// PARAMS: whitespace-separated numbers written by step_loop_vs_numba.py: n, then p[14] (gamma, mu,
// nu, rho, lambda, k_sigma, k_alpha, alpha, delta, c_hat0, k_s0, u_min, u_max, accel_scale), D[4x4]
// and G[4x3] row-major (the stage's RK4 map), qv[8] and qn[8] (Q^2 coefficients f00 f01 f10 f11
// g00 g10 g01 g11). Prints "cpp olnn_smc: N ns/step (min M; thread CPU C ns/step)" (medians) and
// writes the last repeat's trace, 22 x n float64, to TRACE_OUT.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <vector>

namespace {
// The stage (plant-and-paper.md), as numba_step_loop.py.
constexpr double kK = 30515.0, kA = 32064.0;
constexpr double kBwA = 0.2113, kBwB = 2.873, kBwG = 1.1585;
constexpr double kUMin = 0.0, kUMax = 10.0, kXMin = 0.0, kXMax = 20.0, kDt = 2e-4;

double quantize(double v, double lo, double q) {
  double c = std::floor((v - lo) / q + 0.5);
  c = std::min(std::max(c, 0.0), 65535.0);
  return lo + c * q;
}

double bouc_wen(double w, double du, double Ad) {
  if (du == 0.0) return w;
  const double sg = du > 0.0 ? 1.0 : -1.0;
  double L = std::fabs(du);
  if (sg * w < 0.0) {
    const double ko = kBwB - kBwG;
    const double Ls = std::log1p(std::fabs(w) * ko / Ad) / ko;
    if (Ls >= L) return w - (sg * Ad / ko - w) * std::expm1(-ko * L);
    w = 0.0;
    L = L - Ls;
  }
  const double ks = kBwB + kBwG;
  return w - (sg * Ad / ks - w) * std::expm1(-ks * L);
}

double thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

// closed_loop(n, dt, D, G, qv, qn, p, out) of numba_step_loop.py; out is 22 x n, row-major.
void closed_loop(int n, const double* p, const double* D, const double* G, const double* qv, const double* qn,
                 double* out) {
  const double gamma = p[0], mu = p[1], nu = p[2], rho = p[3], lam = p[4], k_sig = p[5], k_alpha = p[6],
               alpha = p[7], delta = p[8], c0 = p[9], ks0 = p[10], umin = p[11], umax = p[12], scale = p[13];
  const double f00 = qn[0], f01 = qn[1], f10 = qn[2], f11 = qn[3], g00 = qn[4], g10 = qn[5], g01 = qn[6], g11 = qn[7];
  const double q_u = (kUMax - kUMin) / 65535.0, q_x = (kXMax - kXMin) / 65535.0;
  const double dp = kA / kK, Ad = kBwA * dp, w_ref = 2.0 * M_PI * 1.0;
  const double decay = std::exp(-mu * kDt), rho_h = rho * kDt, tau2 = gamma * gamma;
  const double u_hold = quantize(3.0 * kK / kA, kUMin, q_u);
  double s[4] = {dp * u_hold, 0.0, u_hold, u_hold}, ds[4];
  double bw = 0.0, u_last = u_hold, vp = 0.0, vq = 0.0, vin = 0.0;
  double phi[8], lastp[8] = {}, pp[8] = {}, qp[8] = {};
  double px = 0.0, qx = 0.0, lastx = 0.0, pu = 0.0, qu = 0.0;
  double Mm[9][9] = {}, Nv[9] = {}, th[9] = {}, psi[9] = {}, mt[9];
  double ks = ks0, u_prev = u_hold;
  const auto N = static_cast<std::size_t>(n);
  for (int k = 0; k < n; ++k) {
    const double t = k * kDt;
    const double y = quantize(s[0], kXMin, q_x);  // 1. measure
    const double cs = std::cos(w_ref * t), sn = std::sin(w_ref * t);
    const double xd = 5.0 - 2.0 * cs, xd1 = 2.0 * w_ref * sn, xd2 = 2.0 * w_ref * w_ref * cs;
    const double e1 = std::exp(-0.1 * y), e2 = e1 * e1, e5 = e2 * e2 * e1, e10 = e5 * e5;  // 2. control
    phi[0] = 1.0 / (1.0 + e1);
    phi[1] = 1.0 / (1.0 + e2);
    phi[2] = 1.0 / (1.0 + e5);
    phi[3] = 1.0 / (1.0 + e10);
    phi[4] = phi[0] * phi[0];
    phi[5] = phi[1] * phi[1];
    phi[6] = phi[0] * phi[1];
    phi[7] = phi[2] * phi[3];
    if (k == 0) {
      vp = y, vq = 0.0, vin = y;
      double nrm = 0.0;
      for (int i = 0; i < 8; ++i) {
        lastp[i] = pp[i] = phi[i];
        qp[i] = 0.0;
        nrm += phi[i] * phi[i];
      }
      px = lastx = y, qx = 0.0, pu = u_prev, qu = 0.0;
      for (int i = 0; i < 8; ++i) th[i] = (u_prev / nrm) * phi[i];
      th[8] = c0 / scale;
    } else {
      const double dv = y - vin;
      const double vp1 = qv[0] * vp + qv[1] * vq + qv[4] * vin + qv[6] * dv;
      vq = qv[2] * vp + qv[3] * vq + qv[5] * vin + qv[7] * dv;
      vp = vp1, vin = y;
      for (int i = 0; i < 8; ++i) {
        const double dph = phi[i] - lastp[i];
        const double a = f00 * pp[i] + f01 * qp[i] + g00 * lastp[i] + g01 * dph;
        qp[i] = f10 * pp[i] + f11 * qp[i] + g10 * lastp[i] + g11 * dph;
        pp[i] = a, lastp[i] = phi[i];
      }
      const double dx = y - lastx;
      const double px1 = f00 * px + f01 * qx + g00 * lastx + g01 * dx;
      qx = f10 * px + f11 * qx + g10 * lastx + g11 * dx;
      px = px1, lastx = y;
      const double pu1 = f00 * pu + f01 * qu + g00 * u_prev;
      qu = f10 * pu + f11 * qu + g10 * u_prev;
      pu = pu1;
      double nrm = 0.0;
      for (int i = 0; i < 8; ++i) {
        psi[i] = pp[i];
        nrm += psi[i] * psi[i];
      }
      psi[8] = scale * (y - px - 2.0 * gamma * qx) / tau2;
      nrm += psi[8] * psi[8];
      const double wgt = (1.0 - decay) / (nu + nrm);
      for (int i = 0; i < 9; ++i) {
        const double wi = wgt * psi[i];
        for (int j = 0; j < 9; ++j) Mm[i][j] = decay * Mm[i][j] + wi * psi[j];
        Nv[i] = decay * Nv[i] + (wgt * pu) * psi[i];
      }
      for (int i = 0; i < 9; ++i) {
        double acc = 0.0;
        for (int j = 0; j < 9; ++j) acc = acc + th[j] * Mm[i][j];
        mt[i] = acc;
      }
      for (int i = 0; i < 9; ++i) th[i] = th[i] + rho_h * (Nv[i] - mt[i]);
    }
    const double c_hat = th[8] * scale;
    double u_nn = 0.0;
    for (int i = 0; i < 8; ++i) u_nn += th[i] * phi[i];
    const double e = y - xd, e_dot = vq - xd1, sigma = lam * e + e_dot;
    const double sgn = sigma > 0.0 ? 1.0 : (sigma < 0.0 ? -1.0 : 0.0);
    const double u_smc = c_hat * (-lam * e_dot + xd2) - ks * sgn - k_sig * sigma;
    const double adapt = std::fabs(e) > delta ? kDt * alpha : 0.0;
    const double ks_next = ks + adapt * (std::fabs(sigma) + k_alpha * sigma);
    const double u_cmd = u_nn + u_smc;  // eq. (44)
    u_prev = std::min(std::max(u_cmd, umin), umax);
    const double u = quantize(u_cmd, kUMin, q_u);  // 3. DAC
    bw = bouc_wen(bw, u - u_last, Ad);               // 4. hysteresis jump
    u_last = u;
    double* o = out + k;
    o[0] = t, o[N] = xd, o[2 * N] = y, o[3 * N] = s[0], o[4 * N] = u, o[5 * N] = e, o[6 * N] = 0.0;
    o[7 * N] = u_nn, o[8 * N] = u_smc, o[9 * N] = ks_next, o[10 * N] = c_hat;
    for (int i = 0; i < 8; ++i) o[(11 + i) * N] = -th[i];
    o[19 * N] = sigma;
    double uh = 0.0;
    for (int i = 0; i < 9; ++i) uh += th[i] * psi[i];
    o[20 * N] = uh, o[21 * N] = pu;
    ks = ks_next;
    for (int i = 0; i < 4; ++i)  // 5. one RK4 step of the stage: s <- s + (D s + G [u, w, d])
      ds[i] = D[i * 4 + 0] * s[0] + D[i * 4 + 1] * s[1] + D[i * 4 + 2] * s[2] + D[i * 4 + 3] * s[3] +
              (G[i * 3 + 0] * u + G[i * 3 + 1] * bw);
    for (int i = 0; i < 4; ++i) s[i] = s[i] + ds[i];
  }
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: %s PARAMS TRACE_OUT [repeats]\n", argv[0]);
    return 2;
  }
  const int repeats = argc > 3 ? std::max(1, std::atoi(argv[3])) : 9;
  std::FILE* f = std::fopen(argv[1], "r");
  if (!f) {
    std::fprintf(stderr, "cannot read %s\n", argv[1]);
    return 2;
  }
  double n_d = 0.0, p[14], D[16], G[12], qv[8], qn[8];
  bool ok = std::fscanf(f, "%lf", &n_d) == 1;
  auto read = [&](double* a, int m) {
    for (int i = 0; i < m; ++i) ok = ok && std::fscanf(f, "%lf", &a[i]) == 1;
  };
  read(p, 14), read(D, 16), read(G, 12), read(qv, 8), read(qn, 8);
  std::fclose(f);
  const int n = static_cast<int>(n_d);
  if (!ok || n < 2 || n > 10'000'000) {
    std::fprintf(stderr, "%s: expected n (2..1e7) and 58 numbers\n", argv[1]);
    return 2;
  }
  std::vector<double> out(22 * static_cast<std::size_t>(n));
  std::vector<double> wall, cpu;
  for (int r = 0; r < repeats; ++r) {
    const double c0 = thread_cpu_ns();
    const auto t0 = std::chrono::steady_clock::now();
    closed_loop(n, p, D, G, qv, qn, out.data());
    const auto t1 = std::chrono::steady_clock::now();
    cpu.push_back((thread_cpu_ns() - c0) / n);
    wall.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / n);
  }
  std::sort(wall.begin(), wall.end());
  std::sort(cpu.begin(), cpu.end());
  std::printf("cpp olnn_smc: %.0f ns/step (min %.0f; thread CPU %.0f ns/step)\n", wall[wall.size() / 2], wall.front(),
              cpu[cpu.size() / 2]);
  std::FILE* o = std::fopen(argv[2], "wb");
  if (!o || std::fwrite(out.data(), sizeof(double), out.size(), o) != out.size()) {
    std::fprintf(stderr, "cannot write %s\n", argv[2]);
    return 1;
  }
  std::fclose(o);
  return 0;
}

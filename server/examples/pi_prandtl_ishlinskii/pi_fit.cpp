// pi_fit: fits the Prandtl-Ishlinskii model x = x0 + sum_i w_i z_{r_i}[u] by linear least
// squares to an open-loop trace, and prints the plugin's parameters as JSON (a params object for
// "controller": {"type": "pi_prandtl_ishlinskii", "params": ...}).
//   pealab run open_loop_1hz.json --trace ol.csv && pi_fit ol.csv --operators 4
// or a stored run: curl -s 'http://127.0.0.1:8080/api/runs/ID/trace?format=csv' > ol.csv.
// Thresholds are spread evenly, r_i = i/(n+1) * (max u - min u) / 2 (Kuhnen & Janocha); the
// weights follow from the normal equations (Eigen's QR). Samples with t < --from are skipped.
#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "prandtl_ishlinskii.hpp"

namespace {
int usage() {
  std::cerr << "usage: pi_fit TRACE.csv [--operators N (1-8, default 4)] [--from T (s, default 0)] "
               "[--input u] [--output x]\n";
  return 2;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  std::string file = argv[1], in_name = "u", out_name = "x";
  std::size_t n = 4;
  double from = 0.0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (i + 1 >= argc) return usage();
    if (a == "--operators") n = static_cast<std::size_t>(std::atoi(argv[++i]));
    else if (a == "--from") from = std::atof(argv[++i]);
    else if (a == "--input") in_name = argv[++i];
    else if (a == "--output") out_name = argv[++i];
    else return usage();
  }
  if (n < 1 || n > pi_hysteresis::kMaxOperators) return usage();
  std::ifstream f(file);
  if (!f) {
    std::cerr << "pi_fit: cannot read " << file << "\n";
    return 2;
  }
  std::string line;
  std::getline(f, line);
  std::vector<std::string> names;
  {
    std::stringstream ss(line);
    for (std::string c; std::getline(ss, c, ',');) names.push_back(c);
  }
  int it = -1, iu = -1, ix = -1;
  for (int i = 0; i < static_cast<int>(names.size()); ++i) {
    if (names[i] == "t") it = i;
    if (names[i] == in_name) iu = i;
    if (names[i] == out_name) ix = i;
  }
  if (it < 0 || iu < 0 || ix < 0) {
    std::cerr << "pi_fit: " << file << " needs columns t, " << in_name << " and " << out_name << "\n";
    return 2;
  }
  std::vector<double> u, x;
  while (std::getline(f, line)) {
    std::stringstream ss(line);
    std::vector<double> row;
    for (std::string c; std::getline(ss, c, ',');) row.push_back(std::strtod(c.c_str(), nullptr));
    if (row.size() != names.size() || row[it] < from) continue;
    u.push_back(row[iu]);
    x.push_back(row[ix]);
  }
  if (u.size() < 10 * (n + 2)) {
    std::cerr << "pi_fit: too few samples (" << u.size() << ")\n";
    return 2;
  }
  double lo = u[0], hi = u[0];
  for (double v : u) lo = std::min(lo, v), hi = std::max(hi, v);
  pi_hysteresis::PlayBank bank;
  bank.n = n;
  for (std::size_t i = 0; i <= n; ++i) bank.r[i] = static_cast<double>(i) / static_cast<double>(n + 1) * (hi - lo) / 2.0;
  bank.rest(u[0]);
  Eigen::MatrixXd A(u.size(), n + 2);
  Eigen::VectorXd b(u.size());
  for (std::size_t k = 0; k < u.size(); ++k) {
    bank.step(u[k]);
    A(k, 0) = 1.0;
    for (std::size_t i = 0; i <= n; ++i) A(k, 1 + i) = bank.z[i];
    b(k) = x[k];
  }
  const Eigen::VectorXd sol = A.colPivHouseholderQr().solve(b);
  const double rms = std::sqrt((A * sol - b).squaredNorm() / static_cast<double>(u.size()));
  std::printf("{\"n\": %zu, \"x0\": %.8g", n, sol(0));
  for (std::size_t i = 0; i <= n; ++i) std::printf(", \"w%zu\": %.8g", i, sol(1 + i));
  for (std::size_t i = 1; i <= n; ++i) std::printf(", \"r%zu\": %.8g", i, bank.r[i]);
  std::printf("}\n");
  std::fprintf(stderr, "pi_fit: %zu samples, u in [%.4g, %.4g] V, residual rms %.4g um\n", u.size(), lo, hi, rms);
  return 0;
}

#include "experiment/probe.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace pealab {

ProbeAnalysis analyse_probe(const ExperimentConfig& cfg, std::span<const double> t, std::span<const double> exc,
                            std::span<const double> u, std::span<const double> x, double from, double to,
                            std::size_t segment, double f_max) {
  const auto& ex = cfg.excitation;
  if (!ex.enabled()) throw std::invalid_argument("the run has no probe (experiment field `excitation`)");
  const std::size_t n = std::min({t.size(), exc.size(), u.size(), x.size()});
  std::size_t first = 0;
  while (first < n && t[first] < from) ++first;
  std::size_t last = first;
  while (last < n && t[last] < to) ++last;
  const std::size_t have = last - first;
  const auto period = static_cast<std::size_t>(ex.period_samples(cfg.dt));
  ProbeAnalysis a;
  a.window.from = have ? t[first] : from;
  std::size_t len = have;
  if (period > 0) {
    a.window.periods = have / period;
    if (a.window.periods == 0)
      throw std::invalid_argument("the window [" + std::to_string(from) + ", " + std::to_string(to) + ") s holds " +
                                  std::to_string(have) + " samples, less than one period of the probe (" +
                                  std::to_string(period) + " samples)");
    len = a.window.periods * period;
  }
  a.window.samples = len;
  a.window.to = have ? a.window.from + static_cast<double>(len) * cfg.dt : to;
  if (segment == 0 && period == 0 && !ex.noise) segment = sweep_segment(1.0 / cfg.dt, sweep_rate(ex.signal), len);
  auto cut = [&](std::span<const double> s) { return s.subspan(first, len); };
  a.loop = measure_loop(ex.at, cut(exc), cut(u), cut(x), 1.0 / cfg.dt, period, segment, f_max);
  return a;
}

Probe::Probe(const ExperimentConfig& cfg, int lead, std::size_t keep)
    : cfg_(cfg), exc_(cfg.excitation, cfg.dt, cfg.seed), lead_(cfg.excitation.at == ExcitationConfig::At::kU ? lead : 0),
      t_(keep), e_(keep), u_(keep), x_(keep) {}

ProbeAnalysis Probe::analyse() const {
  const auto s = [&](const std::vector<double>& v) { return std::span<const double>(v.data(), n_); };
  return analyse_probe(cfg_, s(t_), s(e_), s(u_), s(x_), cfg_.metrics.from, cfg_.metrics.to);
}

}  // namespace pealab

#include "experiment/paper_scenarios.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

namespace {
Scenario sine(const std::string& id, const std::string& title, double f, double duration) {
  Scenario s{id, title, {}, title.substr(5)};  // "sine 1 Hz" -> "1 Hz"
  auto& c = s.config;
  c.name = title;
  c.scenario = id;
  c.duration = duration;
  c.reference.type = ReferenceConfig::Type::kSine;
  c.reference.amplitude = 2.0;
  c.reference.frequency = f;
  c.reference.offset = 5.0;
  // Steady window: the last max(1/f, 1 s) of the run (plant-and-paper.md §4).
  c.metrics.from = duration - std::max(1.0 / f, 1.0);
  c.metrics.to = duration;
  return s;
}
}  // namespace

std::vector<Scenario> paper_scenarios() {
  std::vector<Scenario> v;
  v.push_back(sine("sine_0.1hz", "sine 0.1 Hz", 0.1, 30.0));
  v.push_back(sine("sine_1hz", "sine 1 Hz", 1.0, 5.0));
  v.push_back(sine("sine_2hz", "sine 2 Hz", 2.0, 5.0));
  v.push_back(sine("sine_10hz", "sine 10 Hz", 10.0, 5.0));
  Scenario h{"hybrid_2+5hz", "hybrid 2+5 Hz with input step", {}, "Hybrid"};
  auto& c = h.config;
  c.name = h.title;
  c.scenario = h.id;
  c.duration = 5.0;
  c.reference.type = ReferenceConfig::Type::kMultisine;
  c.reference.offset = 5.5;  // plant-and-paper.md §4: x_hyb = 5.5 um
  c.reference.tones = {{2.0, 2.0}, {2.0, 5.0}};
  c.disturbances = {{DisturbanceConfig::Type::kStep, 2.5, 1.0}};  // "1 um" at the input, from 2.5 s
  c.metrics.from = 0.0;  // e_max of the disturbance test is over the whole run (Table 2)
  c.metrics.to = 5.0;
  v.push_back(std::move(h));
  return v;
}

namespace {
// Equal up to rounding: a config that went through JSON and back still matches.
bool same(double a, double b) { return a == b || std::abs(a - b) <= 1e-9 * std::max(std::abs(a), std::abs(b)); }
}  // namespace

std::optional<Scenario> find_paper_scenario(std::string_view id) {
  for (auto& s : paper_scenarios())
    if (s.id == id) return std::move(s);
  return std::nullopt;
}

std::string scenario_departure(const ExperimentConfig& cfg, const Scenario& s) {
  const ExperimentConfig& p = s.config;
  if (!same(cfg.duration, p.duration)) return "duration";
  if (!same(cfg.settle, p.settle)) return "settle";
  if (!same(cfg.dt, p.dt)) return "dt";
  const ReferenceConfig &r = cfg.reference, &q = p.reference;
  using T = ReferenceConfig::Type;
  if (r.type != q.type) return "reference.type";
  if (!same(r.offset, q.offset)) return "reference.offset";
  if (r.type == T::kSine || r.type == T::kTriangle) {
    if (!same(r.amplitude, q.amplitude)) return "reference.amplitude";
    if (!same(r.frequency, q.frequency)) return "reference.frequency";
  } else if (r.type == T::kMultisine) {
    if (r.tones.size() != q.tones.size()) return "reference.tones";
    for (std::size_t i = 0; i < r.tones.size(); ++i) {
      const std::string at = "reference.tones[" + std::to_string(i) + "]";
      if (!same(r.tones[i].amplitude, q.tones[i].amplitude)) return at + ".amplitude";
      if (!same(r.tones[i].frequency, q.tones[i].frequency)) return at + ".frequency";
    }
  } else {
    return "reference.type";  // the paper's scenarios are sines and a multisine only
  }
  if (cfg.disturbances.size() != p.disturbances.size()) return "disturbances";
  for (std::size_t i = 0; i < cfg.disturbances.size(); ++i) {
    const std::string at = "disturbances[" + std::to_string(i) + "]";
    if (!same(cfg.disturbances[i].time, p.disturbances[i].time)) return at + ".time";
    if (!same(cfg.disturbances[i].amplitude, p.disturbances[i].amplitude)) return at + ".amplitude";
  }
  if (!same(cfg.metrics.from, p.metrics.from)) return "metrics.from";
  const double to = std::isfinite(cfg.metrics.to) ? cfg.metrics.to : cfg.duration;
  if (!same(to, p.metrics.to)) return "metrics.to";
  return "";
}

std::string matching_paper_scenario(const ExperimentConfig& cfg) {
  for (const auto& s : paper_scenarios())
    if (scenario_departure(cfg, s).empty()) return s.id;
  return "";
}

}  // namespace pealab

#include "experiment/paper_scenarios.hpp"

#include <algorithm>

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
  // Steady window: the last max(1/f, 1 s) of the run (PLANT.md §4).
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
  c.reference.offset = 5.5;  // PLANT.md §4: x_hyb = 5.5 um
  c.reference.tones = {{2.0, 2.0}, {2.0, 5.0}};
  c.disturbances = {{DisturbanceConfig::Type::kStep, 2.5, 1.0}};  // "1 um" at the input, from 2.5 s
  c.metrics.from = 0.0;  // e_max of the disturbance test is over the whole run (Table 2)
  c.metrics.to = 5.0;
  v.push_back(std::move(h));
  return v;
}

}  // namespace pealab

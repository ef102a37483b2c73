#pragma once
// The paper's experiments as ready configs (plant-and-paper.md §4; paper Sections 6.2.1-6.2.3).
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "experiment/experiment_config.hpp"

namespace pealab {

/// One of the paper's scenarios with its controller left to the caller.
struct Scenario {
  std::string id;     ///< "sine_0.1hz", "sine_1hz", "sine_2hz", "sine_10hz", "hybrid_2+5hz"
  std::string title;  ///< human title
  ExperimentConfig config;  ///< controller = open_loop; metrics = the steady window of plant-and-paper.md §4
  std::string label;  ///< short column label as Table 2 prints it: "0.1 Hz", ..., "Hybrid"
};

/// The four sines (offset 5 um, amplitude 2 um; 0.1 Hz for 30 s, others 5 s) and the hybrid
/// 2 + 5 Hz test with the +1 um input step at 2.5 s. Each with a 1 s settle at dt = 0.2 ms.
std::vector<Scenario> paper_scenarios();

/// The paper scenario with this id, if there is one.
std::optional<Scenario> find_paper_scenario(std::string_view id);

/// Empty when `cfg` still is scenario `s`: same reference, disturbances, duration, settle, dt and
/// metrics window (controller, plant, noise and seed are free: the suite runs a scenario on a
/// perturbed stage too). Otherwise the first field that departs, in the experiment JSON's
/// spelling, e.g. "reference.frequency".
std::string scenario_departure(const ExperimentConfig& cfg, const Scenario& s);

/// The id of the paper scenario `cfg` is, or "" when it is none of them.
std::string matching_paper_scenario(const ExperimentConfig& cfg);

}  // namespace pealab

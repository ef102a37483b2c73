#pragma once
// A study spec (a base experiment plus axes) <-> its points. Two forms:
//   grid:        {"name", "base": EXPERIMENT, "grid": {PATH: [v, ...] | {"linspace": [a, b, n]}
//                                                         | {"logspace": [a, b, n]}}}
//   Monte-Carlo: {"name", "base", "samples": N, "seed": S,
//                 "vary": {PATH: {"relative": r} | {"uniform": [lo, hi]} | {"normal": [mean, std]}}}
// PATH is a dotted path into the experiment JSON ("reference.frequency", "backend.plant.k",
// "controller.params.kp", "controller.type", "seed", "disturbances[0].amplitude"). A grid's points
// are the product of its axes, in the order the spec writes them (the last fastest): the spec is
// kept as an ordered_json, and so is every document that carries it (stored studies, shard
// files). Both together: each grid point gets the same N samples (the sample index varies
// fastest). Every point's config is checked by the normal parse_experiment when the spec is
// parsed, so a bad point is reported (naming the point and the path) before anything runs.
// Points run on the simulated stage, metrics only: a base or an axis that asks for a stage is
// refused here (the one check the CLI and the API share), and the trace-size limit
// (ParseLimits::max_values) holds only for the points run again with their traces.
#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiment/experiment_config.hpp"
#include "experiment/study.hpp"
#include "json/experiment_json.hpp"
#include "json/preset_json.hpp"

namespace pealab::json {

/// Most points one study may have (bounds the work one spec can ask for).
inline constexpr std::size_t kMaxStudyPoints = 100'000;

class Study {
 public:
  /// Validates the spec and every point's config. Throws ConfigError naming the axis and path.
  /// `presets` resolves a `controller.preset` of the base at every point, for that point's
  /// controller type (so `controller.type` may be an axis); without it a preset is refused.
  static Study parse(const nlohmann::ordered_json& spec, const ParseLimits& limits = {}, PresetLookup presets = {});
  /// The same from text (json_body's checks: syntax, nesting depth), keeping the axes' order.
  static Study parse_text(const std::string& text, const ParseLimits& limits = {}, PresetLookup presets = {});

  const std::string& name() const noexcept { return name_; }
  /// "grid", "monte_carlo", or "grid_monte_carlo" (both: every grid point gets the same samples).
  const std::string& kind() const noexcept { return kind_; }
  /// The spec as given, in its order (stored with the study, copied into shard files).
  const nlohmann::ordered_json& spec() const noexcept { return spec_; }
  /// Axis paths, in point order.
  std::vector<std::string> axes() const;
  std::size_t size() const noexcept { return size_; }
  /// Runs whose traces a stored study keeps: the best and the worst `keep_traces` by `rank_by`.
  int keep_traces() const noexcept { return keep_traces_; }
  const std::string& rank_by() const noexcept { return rank_by_; }

  /// {PATH: VALUE} of point k.
  nlohmann::json point(std::size_t k) const;
  /// The experiment JSON of point k (the base with the point's values set; a preset not resolved).
  nlohmann::json config(std::size_t k) const;
  /// The gain preset the base names ("" when none): every point's params start from it.
  std::string preset() const;
  /// parse_experiment(config(k)) for a metrics-only run (no trace-size limit); a ConfigError
  /// names the point and the path.
  ExperimentConfig experiment(std::size_t k) const;
  /// The same for a run that keeps its trace: the trace-size limit holds too.
  ExperimentConfig traced_experiment(std::size_t k) const;

 private:
  struct Axis {
    std::string path;
    std::vector<nlohmann::json> values;  // grid
    study::Distribution dist;            // Monte-Carlo
    double base_value = 0.0;             // Monte-Carlo relative: the base's value at path
    bool integer = false;                // Monte-Carlo: the base's value is an integer (seed)
  };
  ExperimentConfig experiment_with(std::size_t k, const ParseLimits& limits) const;
  std::string name_, kind_;
  nlohmann::ordered_json spec_;
  nlohmann::json base_;
  std::vector<Axis> axes_;
  std::vector<std::size_t> sizes_;
  std::size_t size_ = 0;
  std::size_t grid_axes_ = 0;  // axes_[0, grid_axes_) are the grid's, the rest are varied
  std::size_t samples_ = 0;    // Monte-Carlo samples per grid point (0: no vary)
  std::uint64_t seed_ = 1;
  int keep_traces_ = 3;
  std::string rank_by_ = "e_rms";
  ParseLimits limits_;          // as given: for traced runs
  ParseLimits metrics_limits_;  // without the trace-size limit: for metrics-only points
  PresetLookup presets_;        // controller.preset of the base, resolved per point
};

/// Parses text as an ordered_json after json_body's checks (syntax with the path where it broke,
/// nesting depth). Throws ConfigError.
nlohmann::ordered_json parse_ordered(const std::string& text);

/// Sets `value` at dotted `path` inside `doc` (objects are created where missing). Throws
/// ConfigError(field_path, ...) when the path cannot be followed.
void set_path(nlohmann::json& doc, const std::string& path, const nlohmann::json& value, const std::string& field_path);
/// The value at `path`, or nullptr when absent.
const nlohmann::json* find_path(const nlohmann::json& doc, const std::string& path);

}  // namespace pealab::json

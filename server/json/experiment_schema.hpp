#pragma once
// The experiment-level fields (duration, settle, dt, seed, references, disturbances, limits,
// metrics window, backend), declared once: parse_experiment reads its defaults and ranges from
// here, GET /api/schema serves it (the New-experiment form builds its fields from that), and the
// OpenAPI `Experiment` component is generated from it. Defaults come from the core's config
// structs (ExperimentConfig{}, ReferenceConfig{}...), so core and JSON edge cannot disagree.
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>
#include <vector>

namespace pealab::json {

/// One number field of the experiment JSON.
struct FieldSpec {
  std::string name;   ///< key in its object
  std::string label;  ///< form label
  std::string unit;   ///< "" when dimensionless
  double def, min, max;
  std::string help;
  bool integer = false;
};

/// One reference type: its number fields (multisine tones and samples values are arrays).
struct ReferenceSpec {
  std::string type, label, help;
  std::vector<FieldSpec> fields;
};

struct ExperimentSchema {
  std::vector<FieldSpec> general;          ///< duration, settle, dt, seed
  std::vector<ReferenceSpec> references;   ///< the first is the default type
  std::vector<FieldSpec> tone;             ///< multisine tone: amplitude, frequency, phase
  std::size_t max_tones = 64;
  std::size_t max_probe_tones = 4096;      ///< a probe's multisine may cover every bin of its period
  std::vector<FieldSpec> probe_noise;      ///< excitation signal type "noise": amplitude (std)
  std::vector<std::string> probe_points;   ///< excitation.at: "u", "y"
  std::vector<FieldSpec> disturbance;      ///< step disturbance: time, amplitude
  std::size_t max_disturbances = 32;
  std::vector<FieldSpec> metrics;          ///< window from, to (also bounded by settle/duration)
  std::vector<FieldSpec> limits;           ///< divergence limits
  std::vector<FieldSpec> backend;          ///< sim backend: noise_std, delay_samples
  std::vector<FieldSpec> resonance;        ///< sim backend's structural mode: freq_hz, damping
  std::string default_controller;          ///< ControllerConfig{}.type
};

/// The one table (built once, from the core's defaults).
const ExperimentSchema& experiment_schema();
/// The entry `name` of a field list; throws std::logic_error when absent (a programming error).
const FieldSpec& field(const std::vector<FieldSpec>& fields, std::string_view name);
/// The reference type `type`, or nullptr.
const ReferenceSpec* reference_spec(std::string_view type);

/// GET /api/schema: the table, the default experiment (canonical form), trace channels, chart
/// groups, run statuses and metric names.
nlohmann::json schema_json();
/// The stage variants (core/experiment/stage_variants): [{"id", "summary", "backend": the
/// variant applied to the default simulated backend, canonical form}], served by GET /api/plant.
nlohmann::json stage_variants_json();
/// The OpenAPI (JSON Schema) `Experiment` component made from the table.
nlohmann::json experiment_openapi_schema(bool submission = false);

}  // namespace pealab::json

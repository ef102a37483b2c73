#pragma once
// The experiment JSON format <-> core::ExperimentConfig, with one error per bad field naming its
// JSON path, the value and the allowed range. Unknown fields are errors, not ignored.
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "common/param_schema.hpp"
#include "control/controller.hpp"
#include "experiment/experiment_config.hpp"
#include "experiment/metrics.hpp"

namespace pealab::json {

/// A bad field: `field` is its JSON path ("reference.frequency", "disturbances[0].time").
class ConfigError : public std::runtime_error {
 public:
  ConfigError(std::string field, const std::string& message)
      : std::runtime_error(field.empty() ? message : field + ": " + message), field_(std::move(field)) {}
  const std::string& field() const noexcept { return field_; }

 private:
  std::string field_;
};

struct ParseLimits {
  /// Largest samples x channels of one run (bounds memory: 8 bytes each).
  double max_values = 40e6;
  /// Largest samples x RK4 substeps of one run (bounds CPU time; see guides/deployment.md "Bounded cost").
  double max_work = 2e7;
  /// Stage names the server's stages file configures (`"backend": {"type": "stage", "name"}`).
  std::vector<std::string> stages;
};

/// Validates and converts an experiment document. Throws ConfigError.
ExperimentConfig parse_experiment(const nlohmann::json& j, const ParseLimits& limits = {});
/// Parses text first (syntax errors are ConfigErrors with an empty field).
ExperimentConfig parse_experiment_text(const std::string& text, const ParseLimits& limits = {});

/// The full, canonical form of a config (every default spelled out): what gets stored with a run.
nlohmann::json to_json(const ExperimentConfig& cfg);
/// A simulated backend in canonical form: {"type", "plant": {every parameter}, "noise_std",
/// "quantize", "delay_samples", "resonance": {"freq_hz", "damping"}}.
nlohmann::json backend_json(const BackendConfig& backend);
/// {"e_rl", "e_rms", "e_max", "u_rms", "du_max", "stroke", "samples"}; NaN becomes null.
nlohmann::json to_json(const Metrics& m);
/// [{"name", "unit", "default", "min", "max", "help", "integer"}, ...]
nlohmann::json to_json(ParamSchema schema);
/// [{"name", "unit", "group", "help", "axis"?}, ...] (trace channels and controller signals)
nlohmann::json to_json(std::span<const SignalSpec> signals);
/// A number, or null where it is not finite (JSON has no NaN).
nlohmann::json finite_or_null(double v);

/// Controller params object {"name": value} validated against a schema (path prefix for errors).
/// Starts from `base` (schema order) and overrides the named ones.
std::vector<double> parse_params(const nlohmann::json& j, ParamSchema schema,
                                 std::vector<double> base, const std::string& path);

}  // namespace pealab::json

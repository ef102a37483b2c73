#pragma once
// The simulated stages an experiment, the suite, tuning and studies can name. One list, served to
// every layer (CLI, API, dashboard), so "perturbed" means the same stage everywhere.
//   nominal   : the reference stage, identified as in the paper
//   perturbed : pealab's robustness stage, b +20 %, k +10 %, a -10 %, Bouc-Wen A x1.5 (ours: the
//               paper runs no perturbed experiment)
//   realistic : the perturbed stage plus what a real stage adds and no controller here models:
//               capacitive-sensor noise, one sample of transport delay, a structural resonance
//               above the control bandwidth (numbers and sources: plant-and-paper.md "Stage variants")
#include <span>
#include <string_view>

#include "experiment/experiment_config.hpp"

namespace pealab {

inline constexpr std::string_view kNominal = "nominal";
inline constexpr std::string_view kPerturbed = "perturbed";
inline constexpr std::string_view kRealistic = "realistic";

/// The realistic stage's additions (plant-and-paper.md "Stage variants" gives each number's source).
struct RealisticStage {
  /// um rms at 5 kHz sampling (white up to Nyquist, 2.5 kHz): 1.5 nm = 30 pm/sqrt(Hz), between
  /// the 5 and 75 pm/sqrt(Hz) of a capacitive NanoSensor's short and long ranges.
  static constexpr double kNoiseStd = 0.0015;
  /// Samples of command delay: the controller's output is written at the next sample.
  static constexpr int kDelaySamples = 1;
  /// Hz: a flexure mode above the identification chirp (0.01-100 Hz) and the loops' bandwidth,
  /// below Nyquist (2.5 kHz); of the order of an industrial nanopositioner's first mode (739 Hz).
  static constexpr double kModeHz = 1000.0;
  /// zeta: lightly damped (peak 1/(2 zeta) = 25, +28 dB), as flexure modes are.
  static constexpr double kModeDamping = 0.02;
};

/// A named stage variant and what it is, in one line for listings.
struct StageVariant {
  std::string_view id;
  std::string_view summary;
};

/// Every variant, nominal first.
std::span<const StageVariant> stage_variants() noexcept;
/// The variant with this id, or nullptr.
const StageVariant* find_stage_variant(std::string_view id) noexcept;

/// Makes `b` (a simulated backend) the named variant: plant parameters, sensor noise, delay and
/// structural mode (each set, so applying a variant never inherits another's). Throws
/// std::invalid_argument naming the allowed ids for an unknown one.
void apply_stage_variant(BackendConfig& b, std::string_view id);

/// The perturbed stage's plant parameters (from the reference stage's defaults).
PeaStage::Params perturbed_plant() noexcept;

}  // namespace pealab

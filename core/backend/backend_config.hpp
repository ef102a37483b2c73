#pragma once
// What a run's backend is: the simulated stage with its options, or an admin-configured stage by
// name. Part of an experiment's description (experiment/experiment_config.hpp), declared here so
// the backends need nothing of the experiment layer.
#include <string>

#include "plant/pea_stage.hpp"

namespace pealab {

struct BackendConfig {
  std::string type = "sim";  ///< "sim" (built in) | "stage" (a hardware backend the caller supplies)
  std::string stage;         ///< type "stage": the name of an admin-configured stage
  PeaStage::Params plant = PeaStage::default_params();
  double noise_std = 0.0;  ///< um, white Gaussian noise added to x before the ADC
  bool quantize = true;    ///< 16-bit DAC/ADC on (clamping always applies)
  /// Whole samples of transport delay on the command: the voltage computed at sample k reaches
  /// the stage at sample k + delay_samples (0 = none, as the reference stage).
  int delay_samples = 0;
  /// An unmodelled structural mode between actuator and measured platform (plant/structural_mode.hpp).
  struct Resonance {
    double freq_hz = 0.0;   ///< Hz; 0 = off (the reference stage has none)
    double damping = 0.02;  ///< zeta, used when freq_hz > 0
    bool enabled() const noexcept { return freq_hz > 0.0; }
  } resonance;
};

}  // namespace pealab

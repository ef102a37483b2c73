#pragma once
#include <random>
#include <vector>

#include "backend/backend.hpp"
#include "backend/backend_config.hpp"
#include "plant/pea_stage.hpp"
#include "plant/quantizer.hpp"
#include "plant/structural_mode.hpp"

namespace pealab {

/// PeaStage behind a 16-bit DAC and ADC with optional seeded Gaussian sensor noise (plant-and-paper.md §2),
/// and, optionally, a transport delay of whole samples on the command and a structural mode
/// between the actuator and the measured platform (BackendConfig::delay_samples, ::resonance).
class SimulatedStage final : public Backend {
 public:
  SimulatedStage(const PeaStage::Params& plant, double noise_std_um, bool quantize);
  /// Every option of a simulated backend; dt (s) is the sample period the mode is discretised for.
  SimulatedStage(const BackendConfig& config, double dt);

  void reset(std::uint64_t seed, double u_hold) override;
  double read() noexcept override;
  /// Returns the voltage applied to the stage during this sample: with a delay of n samples,
  /// the DAC output of the command n samples ago.
  double write(double u_cmd) noexcept override;
  void advance(double dt, double d_um) noexcept override;
  /// The measured platform: the structural mode's output when there is one, else the stage's x.
  double true_position() const noexcept override { return mode_.enabled() ? mode_.position() : stage_.x(); }
  double dac(double u_cmd) const noexcept override { return dac_(u_cmd); }
  bool healthy() const noexcept override;

  const PeaStage& stage() const noexcept { return stage_; }
  const StructuralMode& mode() const noexcept { return mode_; }

 private:
  PeaStage stage_;
  Quantizer dac_, adc_;
  double noise_std_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
  StructuralMode mode_;
  std::vector<double> delay_;  // the last delay_samples DAC outputs, oldest at head_ (sized once)
  std::size_t head_ = 0;
};

}  // namespace pealab

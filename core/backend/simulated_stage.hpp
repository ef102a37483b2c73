#pragma once
#include <random>

#include "backend/backend.hpp"
#include "plant/pea_stage.hpp"
#include "plant/quantizer.hpp"

namespace pealab {

/// PeaStage behind a 16-bit DAC and ADC with optional seeded Gaussian sensor noise (PLANT.md §2).
class SimulatedStage final : public Backend {
 public:
  SimulatedStage(const PeaStage::Params& plant, double noise_std_um, bool quantize);

  void reset(std::uint64_t seed, double u_hold) override;
  double read() noexcept override;
  double write(double u_cmd) noexcept override;
  void advance(double dt, double d_um) noexcept override;
  double true_position() const noexcept override { return stage_.x(); }
  double dac(double u_cmd) const noexcept override { return dac_(u_cmd); }
  bool healthy() const noexcept override;

  const PeaStage& stage() const noexcept { return stage_; }

 private:
  PeaStage stage_;
  Quantizer dac_, adc_;
  double noise_std_;
  std::mt19937_64 rng_;
  std::normal_distribution<double> normal_{0.0, 1.0};
};

}  // namespace pealab

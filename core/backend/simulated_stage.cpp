#include "backend/simulated_stage.hpp"

#include <cmath>

namespace pealab {

SimulatedStage::SimulatedStage(const PeaStage::Params& p, double noise_std_um, bool quantize)
    : stage_(p),
      dac_(p[PeaStage::kUMin], p[PeaStage::kUMax], static_cast<int>(p[PeaStage::kDacBits]), quantize),
      adc_(p[PeaStage::kXMin], p[PeaStage::kXMax], static_cast<int>(p[PeaStage::kAdcBits]), quantize),
      noise_std_(noise_std_um) {}

void SimulatedStage::reset(std::uint64_t seed, double u_hold) {
  rng_.seed(seed);
  normal_.reset();
  stage_.reset_equilibrium(u_hold);
}

// PLANT.md §2 step 1: y = ADC(x + n).
double SimulatedStage::read() noexcept {
  double x = stage_.x();
  if (noise_std_ > 0.0) x += noise_std_ * normal_(rng_);
  return adc_(x);
}

// Steps 3-4: DAC, then the Bouc-Wen jump of the held input.
double SimulatedStage::write(double u_cmd) noexcept {
  const double u = dac_(u_cmd);
  stage_.apply_input(u);
  return u;
}

// Step 5: RK4 over the sample; d in um of static displacement enters as k*d (PLANT.md §7).
void SimulatedStage::advance(double dt, double d_um) noexcept {
  stage_.integrate(dt, stage_.params()[PeaStage::kK] * d_um);
}

bool SimulatedStage::healthy() const noexcept {
  return std::isfinite(stage_.x()) && std::isfinite(stage_.v()) && std::isfinite(stage_.w()) &&
         std::isfinite(stage_.z1()) && std::isfinite(stage_.z2());
}

}  // namespace pealab

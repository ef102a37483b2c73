#include "backend/simulated_stage.hpp"

#include <algorithm>
#include <cmath>

namespace pealab {

SimulatedStage::SimulatedStage(const PeaStage::Params& p, double noise_std_um, bool quantize)
    : stage_(p),
      dac_(p[PeaStage::kUMin], p[PeaStage::kUMax], static_cast<int>(p[PeaStage::kDacBits]), quantize),
      adc_(p[PeaStage::kXMin], p[PeaStage::kXMax], static_cast<int>(p[PeaStage::kAdcBits]), quantize),
      noise_std_(noise_std_um) {}

SimulatedStage::SimulatedStage(const BackendConfig& c, double dt)
    : SimulatedStage(c.plant, c.noise_std, c.quantize) {
  if (c.resonance.enabled()) mode_.configure(c.resonance.freq_hz, c.resonance.damping, dt);
  delay_.assign(static_cast<std::size_t>(std::max(0, c.delay_samples)), 0.0);
}

void SimulatedStage::reset(std::uint64_t seed, double u_hold) {
  rng_.seed(seed);
  normal_.reset();
  stage_.reset_equilibrium(u_hold);
  if (mode_.enabled()) mode_.reset(stage_.x());
  std::fill(delay_.begin(), delay_.end(), u_hold);  // at rest: the held voltage was applied all along
  head_ = 0;
}

// plant-and-paper.md §2 step 1: y = ADC(x + n), x the measured platform.
double SimulatedStage::read() noexcept {
  double x = true_position();
  if (noise_std_ > 0.0) x += noise_std_ * normal_(rng_);
  return adc_(x);
}

// Steps 3-4: DAC, then the Bouc-Wen jump of the held input. The delay sits after the DAC: it
// stands for the computation and output latency of a sampled controller that writes its result
// at the next sample instant (and the amplifier's lag), so y_k stays the sensor's reading of the
// present position and the metrics, computed from y, measure the stage and not a late reading.
// In the loop's transfer function a command delay and a measurement delay are the same z^-n.
double SimulatedStage::write(double u_cmd) noexcept {
  double u = dac_(u_cmd);
  if (!delay_.empty()) {
    std::swap(u, delay_[head_]);  // u <- the command of delay_samples ago; store today's
    head_ = head_ + 1 == delay_.size() ? 0 : head_ + 1;
  }
  stage_.apply_input(u);
  return u;
}

// Step 5: RK4 over the sample; d in um of static displacement enters as k*d (plant-and-paper.md §7). The
// structural mode follows the actuator, whose position is taken as linear over the sample.
void SimulatedStage::advance(double dt, double d_um) noexcept {
  const double x0 = stage_.x();
  stage_.integrate(dt, stage_.params()[PeaStage::kK] * d_um);
  if (mode_.enabled()) mode_.step(x0, stage_.x());
}

bool SimulatedStage::healthy() const noexcept {
  return std::isfinite(stage_.x()) && std::isfinite(stage_.v()) && std::isfinite(stage_.w()) &&
         std::isfinite(stage_.z1()) && std::isfinite(stage_.z2()) && std::isfinite(mode_.position()) &&
         std::isfinite(mode_.velocity());
}

}  // namespace pealab

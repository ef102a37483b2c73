#pragma once
#include <random>
#include <utility>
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

  // The real-time calls are defined here, inline: the Experiment's step loop calls them on this
  // (final) type directly, so they compile into the loop.
  void reset(std::uint64_t seed, double u_hold) override;
  /// plant-and-paper.md §2 step 1: y = ADC(x + n), x the measured platform.
  double read() noexcept override {
    double x = true_position();
    if (noise_std_ > 0.0) x += noise_std_ * normal_(rng_);
    return adc_(x);
  }
  /// Steps 3-4: DAC, then the Bouc-Wen jump of the held input. Returns the voltage applied to
  /// the stage during this sample: with a delay of n samples, the DAC output of the command n
  /// samples ago.
  double write(double u_cmd) noexcept override {
    double u = dac_(u_cmd);
    if (!delay_.empty()) delayed(u);
    stage_.apply_input(u);
    return u;
  }
  /// Step 5: RK4 over the sample; d in um of static displacement enters as k*d (plant-and-paper.md §7).
  /// The structural mode follows the actuator, whose position is taken as linear over the sample.
  void advance(double dt, double d_um) noexcept override {
    const double x0 = stage_.x();
    stage_.integrate(dt, stage_.params()[PeaStage::kK] * d_um);
    if (mode_.enabled()) mode_.step(x0, stage_.x());
  }
  /// The measured platform: the structural mode's output when there is one, else the stage's x.
  double true_position() const noexcept override { return mode_.enabled() ? mode_.position() : stage_.x(); }
  double dac(double u_cmd) const noexcept override { return dac_(u_cmd); }
  bool healthy() const noexcept override {
    // v * 0 is 0 for a finite v and NaN for inf or NaN: one test for all seven (no branch each).
    const double z = stage_.x() * 0.0 + stage_.v() * 0.0 + stage_.w() * 0.0 + stage_.z1() * 0.0 +
                     stage_.z2() * 0.0 + mode_.position() * 0.0 + mode_.velocity() * 0.0;
    return z == 0.0;
  }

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
  /// u <- the DAC output of delay_samples ago; today's is kept.
  void delayed(double& u) noexcept {
    std::swap(u, delay_[head_]);
    head_ = head_ + 1 == delay_.size() ? 0 : head_ + 1;
  }
};

}  // namespace pealab

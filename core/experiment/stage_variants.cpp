#include "experiment/stage_variants.hpp"

#include <array>
#include <stdexcept>
#include <string>

namespace pealab {

namespace {
constexpr std::array kVariants{
    StageVariant{kNominal, "the reference stage, identified as in the paper"},
    StageVariant{kPerturbed, "b +20 %, k +10 %, a -10 %, Bouc-Wen A x1.5"},
    StageVariant{kRealistic,
                 "perturbed + 1.5 nm rms sensor noise, 1 sample command delay, 1 kHz structural mode (zeta 0.02)"},
};
}  // namespace

std::span<const StageVariant> stage_variants() noexcept { return kVariants; }

const StageVariant* find_stage_variant(std::string_view id) noexcept {
  for (const auto& v : kVariants)
    if (v.id == id) return &v;
  return nullptr;
}

PeaStage::Params perturbed_plant() noexcept {
  auto p = PeaStage::default_params();
  p[PeaStage::kB] *= 1.2;
  p[PeaStage::kK] *= 1.1;
  p[PeaStage::kA] *= 0.9;
  p[PeaStage::kBwA] *= 1.5;  // the hysteretic share of the static gain: loop x1.5 relative to it
  return p;
}

void apply_stage_variant(BackendConfig& b, std::string_view id) {
  const BackendConfig clean{};
  b.noise_std = clean.noise_std;
  b.delay_samples = clean.delay_samples;
  b.resonance = clean.resonance;
  if (id == kNominal) {
    b.plant = PeaStage::default_params();
  } else if (id == kPerturbed) {
    b.plant = perturbed_plant();
  } else if (id == kRealistic) {
    b.plant = perturbed_plant();
    b.noise_std = RealisticStage::kNoiseStd;
    b.delay_samples = RealisticStage::kDelaySamples;
    b.resonance = {RealisticStage::kModeHz, RealisticStage::kModeDamping};
  } else {
    std::string allowed;
    for (const auto& v : kVariants) allowed += (allowed.empty() ? "" : ", ") + std::string(v.id);
    throw std::invalid_argument("unknown stage variant '" + std::string(id) + "'; allowed: " + allowed);
  }
}

}  // namespace pealab

// host_plant.cpp: the C interface of host_plant.h over core's SimulatedStage, with the same calls
// in the same order as pealab plantd's PlantEmulator (reset at begin, write on each applied code,
// advance then read once per sample), so a lockstep run through the C far side equals plantd's
// and the in-process simulation bit for bit.
#include "host_plant.h"

#include <algorithm>
#include <cmath>
#include <optional>

#include "backend/simulated_stage.hpp"
#include "plant/quantizer.hpp"

namespace {

struct HostPlant {
  explicit HostPlant(const pealab::BackendConfig& c)
      : config(c),
        stage(c.plant, c.noise_std, true),
        dac(c.plant[pealab::PeaStage::kUMin], c.plant[pealab::PeaStage::kUMax],
            static_cast<int>(c.plant[pealab::PeaStage::kDacBits])),
        adc(c.plant[pealab::PeaStage::kXMin], c.plant[pealab::PeaStage::kXMax],
            static_cast<int>(c.plant[pealab::PeaStage::kAdcBits])) {}
  pealab::BackendConfig config;
  pealab::SimulatedStage stage;
  pealab::Quantizer dac, adc;
  double dt = 2e-4;
};

std::optional<HostPlant> g_plant;

}  // namespace

extern "C" int host_plant_init(const host_plant_options* o, const char** why) {
  if (!(o->noise_std_um >= 0.0) || !std::isfinite(o->noise_std_um)) return *why = "--noise must be >= 0", -1;
  if (o->delay_samples < 0 || o->delay_samples > 1000) return *why = "--delay-samples must be in [0, 1000]", -1;
  if (!(o->resonance_hz >= 0.0 && o->resonance_hz <= 1e5)) return *why = "--resonance-hz must be in [0, 100000]", -1;
  if (!(o->resonance_damping >= 1e-4 && o->resonance_damping <= 10.0))
    return *why = "--resonance-damping must be in [0.0001, 10]", -1;
  pealab::BackendConfig c;
  c.plant = pealab::PeaStage::default_params();
  c.noise_std = o->noise_std_um;
  c.delay_samples = o->delay_samples;
  c.resonance = {o->resonance_hz, o->resonance_damping};
  g_plant.emplace(c);
  return 0;
}

extern "C" uint32_t host_plant_dac_max_code(void) { return static_cast<uint32_t>(g_plant->dac.max_code()); }
extern "C" uint32_t host_plant_adc_max_code(void) { return static_cast<uint32_t>(g_plant->adc.max_code()); }
extern "C" uint32_t host_plant_dac_code(double u) { return static_cast<uint32_t>(g_plant->dac.code(u)); }
extern "C" double host_plant_dac_volts(uint32_t code) { return g_plant->dac.value(static_cast<double>(code)); }

extern "C" void host_plant_begin(uint64_t seed, uint32_t code, double dt_s) {
  HostPlant& p = *g_plant;
  // The mode's exact discretisation and the delay line need dt: rebuilt per begin, as plantd does
  // (outside the loop's steady state: the host waits for the begin's acknowledgement).
  if (p.config.delay_samples > 0 || p.config.resonance.enabled()) p.stage = pealab::SimulatedStage(p.config, dt_s);
  p.dt = dt_s;
  p.stage.reset(seed, p.dac.value(static_cast<double>(code)));  // at rest for the held voltage (plant-and-paper.md, "Initial conditions")
}

extern "C" void host_plant_write(uint32_t code) { (void)g_plant->stage.write(g_plant->dac.value(static_cast<double>(code))); }
extern "C" void host_plant_tick(void) { g_plant->stage.advance(g_plant->dt, 0.0); }
extern "C" uint32_t host_plant_adc_code(void) { return static_cast<uint32_t>(g_plant->adc.code(g_plant->stage.read())); }

/* host_plant.h: the host port's "DAC and ADC", wired to pealab's reference stage (the same
 * SimulatedStage and Quantizer code `pealab plantd` and the in-process simulation run), behind a
 * small C interface. One plant per process. */
#ifndef PEALAB_FAR_SIDE_HOST_PLANT_H
#define PEALAB_FAR_SIDE_HOST_PLANT_H

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

struct host_plant_options {
  double noise_std_um;      /* sensor noise, seeded by each begin (web/docs/design/plant-and-paper.md, "One sample") */
  int delay_samples;        /* command delay in whole samples (backend.delay_samples) */
  double resonance_hz;      /* structural mode (backend.resonance.freq_hz); 0 = off */
  double resonance_damping; /* its damping ratio */
};

/* Builds the plant (reference parameters); 0, or -1 with a message in `why` (static text). */
int host_plant_init(const struct host_plant_options* o, const char** why);
uint32_t host_plant_dac_max_code(void);
uint32_t host_plant_adc_max_code(void);
/* The DAC code of u volts (rounded and clamped like the link does), and a code's volts. */
uint32_t host_plant_dac_code(double u);
double host_plant_dac_volts(uint32_t code);
/* At rest at the output of `code`, noise seeded by `seed`; the mode discretised for dt. */
void host_plant_begin(uint64_t seed, uint32_t code, double dt_s);
void host_plant_write(uint32_t code);
void host_plant_tick(void);
uint32_t host_plant_adc_code(void);

#ifdef __cplusplus
}
#endif

#endif

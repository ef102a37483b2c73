#pragma once
// What the lab admin's stages file (`pealab serve --stages FILE`) says about one stage: its
// backend and that backend's settings, its calibration and its safety limits. Parsed and
// range-checked once, at server start, by server/stages/stage_registry; a client can only choose
// a stage by name.
#include <cstdint>
#include <memory>
#include <string>

namespace pealab::stages {

/// A linear converter: code c in [0, 2^bits - 1] <-> volts v = v_min + c (v_max - v_min)/(2^bits - 1),
/// codes rounded half up and clamped like core's Quantizer (so a lockstep emulator run equals the
/// in-process simulation bit for bit).
struct Converter {
  int bits = 16;
  double v_min = 0.0, v_max = 10.0;
};

/// counts <-> V for the amplifier input (DAC) and the sensor output (ADC), and the sensor's
/// V -> um: x_um = offset_um + um_per_v * v. The defaults are the reference stage's converters
/// (plant-and-paper.md §2: u_min..u_max = 0..10 V, x_min..x_max = 0..20 um, 16 bits each) with 1 um/V and
/// no offset, so a lockstep `pealab plantd` run equals the in-process simulation bit for bit.
struct Calibration {
  Converter dac{16, 0.0, 10.0};
  Converter adc{16, 0.0, 20.0};
  double um_per_v = 1.0;
  double offset_um = 0.0;
};

/// Safety limits, enforced below the controller for every command (HardwareStage).
struct SafetyLimits {
  double u_min = 0.0, u_max = 10.0;  ///< V: every command is clamped here
  double max_slew = 1e5;             ///< V/s: |u_k - u_{k-1}| <= max_slew dt
  double x_min = -1.0, x_max = 16.0; ///< um: a measurement outside faults the run
  double safe_u = 0.0;               ///< V: where the output goes on any fault, stop or shutdown
  double ramp_time = 0.1;            ///< s: how long the ramp to safe_u takes at most
  int max_lost = 5;                  ///< consecutive samples without a measurement = link lost
  double min_dt = 1e-4;              ///< s: the shortest sample period a run on this stage may ask for
};

/// The positions (um) the ADC can report at its first and last codes, low to high: a reading
/// there is clipped, not measured (x = offset_um + um_per_v v at v_min and v_max).
struct MeasurableRange {
  double lo = 0.0, hi = 0.0;
};
inline MeasurableRange measurable_range(const Calibration& c) noexcept {
  const double a = c.offset_um + c.um_per_v * c.adc.v_min, b = c.offset_um + c.um_per_v * c.adc.v_max;
  return a <= b ? MeasurableRange{a, b} : MeasurableRange{b, a};
}

class BackendSettings;  // stages/stage_backend.hpp: each backend's own settings

struct StageConfig {
  std::string name;     ///< what experiments name: {"backend": {"type": "stage", "name": ...}}
  std::string backend;  ///< the backend's name (stages/stage_backend.hpp), e.g. "udp" or "comedi"
  std::string description;
  std::shared_ptr<const BackendSettings> settings;  ///< the backend's settings, checked
  Calibration calibration;
  SafetyLimits safety;
};

}  // namespace pealab::stages

#pragma once
// Hardware abstraction (ros2_control shape): read -> controller update -> write -> advance.
// A simulated stage and a DAQ board implement the same four calls; the Experiment owns timing.
#include <cstdint>

namespace pealab {

class Backend {
 public:
  virtual ~Backend() = default;
  /// Setup: the stage rests at the held voltage u_hold; `seed` seeds any noise source.
  virtual void reset(std::uint64_t seed, double u_hold) = 0;
  /// Real-time: measured position (um) at the current sample, after the ADC.
  virtual double read() noexcept = 0;
  /// Real-time: commands u_cmd (V); returns the voltage actually applied (after the DAC).
  virtual double write(double u_cmd) noexcept = 0;
  /// Real-time: advances one sample of dt (s) with an input disturbance of d_um micrometres of
  /// equivalent static displacement (plant-and-paper.md §7; a hardware backend cannot inject it).
  virtual void advance(double dt, double d_um) noexcept = 0;
  /// True position (um) where known (simulation); NaN on hardware.
  virtual double true_position() const noexcept = 0;
  /// Real-time: false once the backend's state is no longer finite (simulation) or faulted.
  virtual bool healthy() const noexcept = 0;
  /// The DAC's output for a command, without applying it (used for the initial hold voltage).
  virtual double dac(double u_cmd) const noexcept = 0;
  /// Why the backend faulted (a static string, e.g. "link lost"), or nullptr while it has not.
  /// A fault ends the Experiment as RunStatus::kFaulted with this reason (hardware backends:
  /// measurement outside the safety window, not finite, link lost, emergency stop).
  virtual const char* fault_reason() const noexcept { return nullptr; }
};

}  // namespace pealab

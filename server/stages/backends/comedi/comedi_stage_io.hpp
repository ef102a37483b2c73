#pragma once
// ComediStageIo: the `comedi` stage backend, a DAQ board through Debian's libcomedi: one analog
// output channel drives the amplifier input, one analog input channel reads the sensor.
// Conversions use the board's calibration where it has one (software calibration file, else
// the driver's hardware calibration), otherwise the linear range; the sensor's um_per_v and
// offset_um of Calibration then give micrometres (its dac/adc converters are not used: the
// board's ranges and maxdata are).
//
// What a DAQ board can and cannot confirm: a reading at the AI's first or last code is reported
// (at_rail: the safety layer faults the run); the applied AO value is not (the board has no
// read-back of its output: applied_code stays -1), and there is no far-side status or watchdog
// (far_fault stays nullptr): a board keeps its last output when pealab dies.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages::comedi {

/// The `comedi` backend's settings (stages file: `device`, `ao_*`, `ai_*`).
struct ComediSettings {
  std::string device = "/dev/comedi0";
  int ao_subdevice = -1, ao_channel = 0, ao_range = 0;  ///< -1: the first AO subdevice
  int ai_subdevice = -1, ai_channel = 0, ai_range = 0;  ///< -1: the first AI subdevice
  std::string ai_aref = "ground";                      ///< ground | common | diff | other
};

class ComediStageIo final : public StageIo {
 public:
  /// Nothing is opened yet; a bad ai_aref or a non-finite calibration throws std::invalid_argument.
  ComediStageIo(ComediSettings settings, Calibration calibration);
  ~ComediStageIo() override;
  ComediStageIo(const ComediStageIo&) = delete;
  ComediStageIo& operator=(const ComediStageIo&) = delete;

  /// Opens the device, finds the AO/AI subdevices (-1: the first of that type), checks the
  /// channels and ranges, and loads the converters. Throws std::runtime_error naming the device
  /// and the cause, e.g. "comedi: cannot open /dev/comedi0: No such file or directory".
  void open() override;
  /// Writes u_hold and resets the counters (the seed is meaningless for hardware).
  void begin(std::uint64_t seed, double u_hold, double dt_s) override;
  /// One synchronous AI conversion (comedi_data_read); round_trip_ns is its duration. A failed
  /// read is a lost sample; a reading at the first or last code is at_rail.
  IoSample read(std::int64_t k, std::int64_t deadline_ns) noexcept override;
  /// One AO write (comedi_data_write) of u_v clamped to the AO range; returns the code's volts.
  double write(std::int64_t k, double u_v) noexcept override;
  double dac(double u_v) const noexcept override;
  double dac_within(double u_v, double lo, double hi) const noexcept override;
  /// Writes u_v and reads the sensor once; "confirmed" means the driver accepted the write (the
  /// board cannot say what its output does).
  std::optional<IoSample> hold_safe(double u_v, double timeout_s) noexcept override;
  IoCounters counters() const noexcept override;
  void close() noexcept override;
  std::string describe() const override { return "comedi " + settings_.device; }

  /// How the conversions are done once open: "softcal", "hardcal" or "linear" (AO / AI).
  std::string conversion() const;

 private:
  struct Impl;
  IoSample sample(unsigned data, std::int64_t round_trip_ns) const noexcept;

  ComediSettings settings_;
  Calibration calibration_;
  unsigned aref_ = 0;
  std::unique_ptr<Impl> impl_;
  std::atomic<std::int64_t> sent_{0}, received_{0}, lost_{0};
};

}  // namespace pealab::stages::comedi

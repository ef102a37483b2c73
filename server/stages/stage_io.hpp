#pragma once
// StageIo: the raw I/O of one physical stage (a UDP hardware-in-the-loop link, a Comedi DAQ
// board, or a fake in tests), in physical units after calibration. It knows nothing of safety
// limits or controllers: HardwareStage (server/stages) wraps it into core's Backend and enforces
// the stage's safety limits below the controller, for every command.
//
// Call order of one run (all on the run's real-time thread, except open/close):
//   open() -> begin(seed, u_hold) -> { read(k) -> write(k, u) } x N -> (ramp to safe_u) -> close()
// read(k) returns the measurement for sample k: for a lockstep link it is the reply to the command
// of sample k-1 (or to begin() for k = 0), waited for until `deadline_ns` at most.
#include <cstdint>
#include <string>

namespace pealab::stages {

/// One measurement, as read at one sample.
struct IoSample {
  bool ok = false;            ///< false: nothing (or only a late reply) arrived before the deadline
  double x_um = 0.0;          ///< calibrated sensor reading (um); meaningful only when ok
  std::int64_t round_trip_ns = -1;  ///< command sent -> its reply received; -1 when unknown
  std::uint32_t status = 0;   ///< far side's status flags (protocol.hpp), 0 when none
};

/// Counters since begin(); read by the loop at the end (and for live display).
struct IoCounters {
  std::int64_t sent = 0;      ///< commands written
  std::int64_t received = 0;  ///< replies matched to their command
  std::int64_t late = 0;      ///< replies that arrived after their sample's deadline (dropped)
  std::int64_t lost = 0;      ///< samples with no reply at all by the deadline
};

class StageIo {
 public:
  virtual ~StageIo() = default;

  /// Setup: opens the device or socket. Throws std::runtime_error with a message naming the
  /// device/address and the cause (e.g. "comedi: cannot open /dev/comedi0: No such file").
  virtual void open() = 0;
  /// Setup: starts a run with the stage at rest at u_hold (V) and the noise seed `seed` (used by
  /// the emulator); returns once the far side has acknowledged. Throws on timeout.
  virtual void begin(std::uint64_t seed, double u_hold, double dt_s) = 0;
  /// Real-time: the measurement for sample k, waiting at most until `deadline_ns`
  /// (CLOCK_MONOTONIC). Never allocates, locks or logs.
  virtual IoSample read(std::int64_t k, std::int64_t deadline_ns) noexcept = 0;
  /// Real-time: commands u_v volts (already clamped and slew-limited) for sample k; returns the
  /// voltage actually applied after the DAC's quantisation. Never allocates, locks or logs.
  virtual double write(std::int64_t k, double u_v) noexcept = 0;
  /// The DAC's output for a command, without sending it.
  virtual double dac(double u_v) const noexcept = 0;
  /// Counters since begin().
  virtual IoCounters counters() const noexcept = 0;
  /// Teardown: the run is over (the output was ramped to safe_u already). Never throws.
  virtual void close() noexcept = 0;
  /// Human-readable description, e.g. "udp 127.0.0.1:9750" or "comedi /dev/comedi0".
  virtual std::string describe() const = 0;
};

}  // namespace pealab::stages

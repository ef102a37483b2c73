#pragma once
// StageIo: the raw I/O of one physical stage (a UDP hardware-in-the-loop link, a Comedi DAQ
// board, or a fake in tests), in physical units after calibration. It knows nothing of safety
// limits or controllers: HardwareStage (server/stages) wraps it into core's Backend and enforces
// the stage's safety limits below the controller, for every command. A backend only reports what
// its far side says (flags, the applied code, a reading at the ADC's rail); HardwareStage decides.
//
// One StageIo per stage lives as long as the server (StageRunner's link): every run on the stage
// and every e-stop of the idle stage go through it, never through a second socket or handle.
//
// Call order of one run (all on the run's real-time thread, except where said):
//   open() once -> begin(seed, u_hold) -> { read(k) -> write(k, u) } x N -> (ramp) -> hold_safe()
// read(k) returns the measurement for sample k: for a lockstep link it is the reply to the command
// of sample k-1 (or to begin() for k = 0), waited for until `deadline_ns` at most.
#include <cstdint>
#include <optional>
#include <string>

namespace pealab::stages {

/// One measurement, as read at one sample.
struct IoSample {
  bool ok = false;            ///< false: nothing (or only a late reply) arrived before the deadline
  double x_um = 0.0;          ///< calibrated sensor reading (um); meaningful only when ok
  std::int64_t round_trip_ns = -1;  ///< command sent -> its reply received; -1 when unknown
  std::uint32_t status = 0;   ///< the far side's raw status word (backend-specific), 0 when none
  /// The far side reports a fault (a static reason naming the flag, e.g. "far side: watchdog
  /// tripped, output safe"), or nullptr.
  const char* far_fault = nullptr;
  bool at_rail = false;       ///< the ADC read its first or last code: clipped, not measured
  /// The DAC code the far side reports applying, and the code of the command it answers;
  /// -1 where the backend cannot know (e.g. a DAQ board does not read its output back).
  std::int64_t applied_code = -1, commanded_code = -1;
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

  /// Setup: opens the device or socket (again after close()). Throws std::runtime_error with a
  /// message naming the device/address and the cause (e.g. "comedi: cannot open /dev/comedi0:
  /// No such file"). Opening an open StageIo does nothing.
  virtual void open() = 0;
  /// Setup: starts a run with the stage held at u_hold (V) and the noise seed `seed` (used by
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
  /// The DAC output nearest u_v that lies in [lo, hi] (a code rounded toward the inside), so a
  /// clamp holds after quantisation. NaN when no code lies in [lo, hi].
  virtual double dac_within(double u_v, double lo, double hi) const noexcept = 0;
  /// Takes the output to u_v now, outside a run (an idle stage's e-stop, the end of a run, a
  /// supervisor taking over from a hung loop: any thread, never concurrently with read/write),
  /// and waits up to `timeout_s` for the far side to confirm. Returns its answer (flags, the
  /// measurement), or nullopt when it did not confirm. Never throws.
  virtual std::optional<IoSample> hold_safe(double u_v, double timeout_s) noexcept = 0;
  /// How long a sample's read may wait at least (the admin's reply timeout), 0 = the loop decides.
  virtual double min_read_window_s() const noexcept { return 0.0; }
  /// Counters since begin().
  virtual IoCounters counters() const noexcept = 0;
  /// Teardown: closes the socket or device (the server is stopping). Never throws.
  virtual void close() noexcept = 0;
  /// Human-readable description, e.g. "udp 127.0.0.1:9750" or "comedi /dev/comedi0".
  virtual std::string describe() const = 0;
};

}  // namespace pealab::stages

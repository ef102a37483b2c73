#pragma once
// HardwareStage: core's Backend over one physical stage's StageIo, with the stage's safety
// limits enforced below the controller, for every command and every measurement:
//   - every command u_k is clamped to [u_min, u_max], slew-limited to
//     |u_k - u_{k-1}| <= max_slew dt, then quantised to a DAC code that still lies in
//     [u_min, u_max] (the clamp holds after quantisation: at most one code beyond the slew step);
//   - the move from the stage's resting output (safe_u) to the run's first command is a pre-roll
//     ramp of ceil(|u_hold - safe_u| / (max_slew dt)) samples, and the end of every run a
//     post-roll ramp to safe_u of ceil(ramp_time / dt) samples; both are recorded (roll());
//   - a measurement outside [x_min, x_max], not finite, or (in the run, not the pre-roll, which
//     starts where the stage rests) at the ADC's first or last code ("measurement at the ADC
//     rail") faults the stage; so does any fault the far side reports
//     (IoSample::far_fault, e.g. "far side: watchdog tripped, output safe"), and a DAC code the
//     far side applies more than one code away from the command for `max_lost` samples in a row;
//   - `max_lost` consecutive samples without a measurement fault it ("link lost");
//   - request_fault() (e-stop, from any thread) faults it at its next sample;
//   - take_over() (a supervisor, when the controller does not return) faults it and takes the
//     link from the loop: the loop sends nothing more, the supervisor ramps the output down.
// A fault is a status with a static reason (fault_reason(); the Experiment then ends `faulted`),
// never an exception: once faulted the stage holds its last output until the post-roll.
#include <atomic>
#include <cstdint>
#include <vector>

#include "backend/backend.hpp"
#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages {

/// The samples of the pre- and post-roll ramps: the command sent and the measurement read.
struct RollRecord {
  std::vector<double> pre_u, pre_x, post_u, post_x;  ///< reserved in reset(); x NaN when none came
};

class HardwareStage final : public Backend {
 public:
  /// Over an opened StageIo that outlives it; `dt` is the run's sample period.
  HardwareStage(StageIo& io, const SafetyLimits& limits, double dt);

  // Backend. reset() starts the run on the far side (StageIo::begin; may throw: setup): at
  // u_hold when that is within one slew step of safe_u, else at safe_u with a pre-roll to come.
  // With defer_begin(), reset() only prepares and begin_now() sends the begin later.
  void reset(std::uint64_t seed, double u_hold) override;
  void defer_begin() noexcept { defer_begin_ = true; }
  /// Setup: the begin that reset() deferred (throws like StageIo::begin).
  void begin_now();
  double read() noexcept override;
  double write(double u_cmd) noexcept override;
  /// One sample on: hardware cannot take a disturbance (the JSON edge refuses them on stages).
  void advance(double dt, double d_um) noexcept override;
  double true_position() const noexcept override;  ///< NaN: nobody knows it on hardware
  bool healthy() const noexcept override { return fault_reason() == nullptr; }
  /// The DAC output of a command after the clamp: quantised inside [u_min, u_max].
  double dac(double u_cmd) const noexcept override;
  const char* fault_reason() const noexcept override { return fault_.load(std::memory_order_acquire); }

  /// Real-time: the deadline (CLOCK_MONOTONIC ns) the next read() may wait until.
  void set_deadline(std::int64_t deadline_ns) noexcept { deadline_ns_ = deadline_ns; }
  /// Round trip of the last read() (ns), -1 when unknown.
  std::int64_t last_round_trip_ns() const noexcept { return round_trip_ns_; }
  /// Any thread: faults the stage at its next sample with a static reason (e.g. "emergency stop").
  void request_fault(const char* why) noexcept;

  /// Samples of the pre-roll still to run (0: none; the run's first command follows begin).
  std::int64_t pre_roll_left() const noexcept { return pre_steps_ - pre_done_; }
  /// Real-time: one sample of the pre-roll (read, then the next ramp command); after its last
  /// command the far side is begun again at u_hold, so the run starts from rest there. Returns
  /// true when the pre-roll is over (done, or faulted: check fault_reason()).
  bool pre_roll_step() noexcept;

  /// Real-time: starts the post-roll from the last output to safe_u (linear, ceil(ramp_time/dt)
  /// samples, so never faster than (u_max - u_min)/ramp_time, which the stages file keeps below
  /// max_slew). Then call ramp_step() once per period until it returns true.
  void ramp_to_safe() noexcept;
  /// Real-time: one sample of the post-roll (reads to stay in step with the far side, then
  /// writes); true once safe_u has been commanded.
  bool ramp_step() noexcept;
  /// The pre- and post-roll samples so far (read after the loop).
  const RollRecord& roll() const noexcept { return roll_; }

  /// Supervisor (any thread): faults the stage with `why` and takes the link from the loop; the
  /// loop reads and writes nothing more. Waits up to `wait_ns` for an I/O call of the loop in
  /// progress to end; false when it did not (the link is taken anyway).
  bool take_over(const char* why, std::int64_t wait_ns) noexcept;
  bool taken_over() const noexcept { return io_owner_.load(std::memory_order_acquire) == kSupervisor; }
  /// Since when (CLOCK_MONOTONIC ns) the controller has the sample: the loop's read returned and
  /// its write has not come yet (0: it does not). The supervisor's hang detection reads it.
  std::int64_t controller_since_ns() const noexcept { return controller_since_.load(std::memory_order_acquire); }
  /// The loop hands the controller a call of its own (setup, a live gain change): watched alike.
  void enter_controller() noexcept;
  void leave_controller() noexcept { controller_since_.store(0, std::memory_order_release); }

  /// The last output actually applied (V).
  double last_output() const noexcept { return last_u_.load(std::memory_order_relaxed); }
  /// Live counters (any thread, relaxed): samples without a measurement, commands clamped to
  /// [u_min, u_max], commands cut by the slew limit, last measurement contact (sample index).
  std::int64_t lost() const noexcept { return lost_.load(std::memory_order_relaxed); }
  std::int64_t clamped() const noexcept { return clamped_.load(std::memory_order_relaxed); }
  std::int64_t slewed() const noexcept { return slewed_.load(std::memory_order_relaxed); }
  std::int64_t last_contact_sample() const noexcept { return last_contact_.load(std::memory_order_relaxed); }
  /// The sample index the next command goes out with (the supervisor continues from it).
  std::int64_t sample_index() const noexcept { return k_.load(std::memory_order_relaxed); }

  StageIo& io() noexcept { return io_; }
  const SafetyLimits& limits() const noexcept { return limits_; }

 private:
  static constexpr int kFree = 0, kLoop = 1, kSupervisor = 2;
  void raise(const char* why) noexcept;
  double clamp_u(double u) const noexcept;
  /// Quantised inside [u_min, u_max] (the last output when no code lies there).
  double quantised(double u) const noexcept;
  /// Which checks a measurement gets: the run's (all), the pre-roll's (all but the ADC rail: the
  /// stage may rest at its sensor's rail at safe_u), the post-roll's (none: it goes safe anyway).
  enum class Checks { kRun, kPreRoll, kNone };
  IoSample measure(Checks checks) noexcept;
  bool io_begin() noexcept;  // the loop takes the link for one call; false when the supervisor has it
  void io_end() noexcept;
  void send(double u) noexcept;  // write one command (already limited); updates last_u_

  StageIo& io_;
  const SafetyLimits limits_;
  const double dt_;
  std::atomic<std::int64_t> k_{0};
  std::int64_t deadline_ns_ = 0;
  std::int64_t round_trip_ns_ = -1;
  int consecutive_lost_ = 0, consecutive_mismatch_ = 0;
  double last_x_;
  std::uint64_t seed_ = 0;
  double u_hold_ = 0.0, start_u_ = 0.0;
  bool defer_begin_ = false;
  std::atomic<double> last_u_{0.0};
  std::atomic<const char*> fault_{nullptr};
  std::atomic<const char*> requested_{nullptr};
  std::atomic<std::int64_t> lost_{0}, clamped_{0}, slewed_{0}, last_contact_{-1};
  std::atomic<int> io_owner_{kFree};
  std::atomic<std::int64_t> controller_since_{0};
  // pre-roll and post-roll
  std::int64_t pre_steps_ = 0, pre_done_ = 0;
  double ramp_from_ = 0.0;
  std::int64_t ramp_steps_ = 1, ramp_done_ = 0;
  RollRecord roll_;
};

}  // namespace pealab::stages

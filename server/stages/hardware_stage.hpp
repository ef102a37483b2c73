#pragma once
// HardwareStage: core's Backend over one physical stage's StageIo, with the stage's safety
// limits enforced below the controller, for every command and every measurement:
//   - every command is clamped to [u_min, u_max] and slew-limited to |u_k - u_{k-1}| <= max_slew dt;
//   - a measurement outside [x_min, x_max], or not finite, faults the stage;
//   - `max_lost` consecutive samples without a measurement fault it ("link lost");
//   - request_fault() (e-stop, from any thread) faults it at its next sample.
// A fault is a status with a static reason (fault_reason(); the Experiment then ends `faulted`),
// never an exception: once faulted the stage holds its last output until ramp_to_safe() takes it
// to safe_u, one ramp_step() per period of the same real-time loop, within ramp_time.
#include <atomic>
#include <cstdint>
#include <memory>

#include "backend/backend.hpp"
#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages {

class HardwareStage final : public Backend {
 public:
  /// Takes the opened StageIo; `dt` is the run's sample period (slew limit and ramp length).
  HardwareStage(std::unique_ptr<StageIo> io, const SafetyLimits& limits, double dt);

  // Backend. reset() starts the run on the far side (StageIo::begin; may throw: setup).
  void reset(std::uint64_t seed, double u_hold) override;
  double read() noexcept override;
  double write(double u_cmd) noexcept override;
  /// One sample on: hardware cannot take a disturbance (the JSON edge refuses them on stages).
  void advance(double dt, double d_um) noexcept override;
  double true_position() const noexcept override;  ///< NaN: nobody knows it on hardware
  bool healthy() const noexcept override { return fault_reason() == nullptr; }
  double dac(double u_cmd) const noexcept override;
  const char* fault_reason() const noexcept override { return fault_.load(std::memory_order_acquire); }

  /// Real-time: the deadline (CLOCK_MONOTONIC ns) the next read() may wait until.
  void set_deadline(std::int64_t deadline_ns) noexcept { deadline_ns_ = deadline_ns; }
  /// Round trip of the last read() (ns), -1 when unknown.
  std::int64_t last_round_trip_ns() const noexcept { return round_trip_ns_; }
  /// Any thread: faults the stage at its next sample with a static reason (e.g. "emergency stop").
  void request_fault(const char* why) noexcept;

  /// Real-time: starts the ramp from the last output to safe_u (linear, ceil(ramp_time/dt)
  /// samples, so never faster than (u_max - u_min)/ramp_time, which the stages file keeps below
  /// max_slew). Then call ramp_step() once per period until it returns true.
  void ramp_to_safe() noexcept;
  /// Real-time: one sample of the ramp (reads to stay in step with the far side, then writes);
  /// true once safe_u has been commanded.
  bool ramp_step() noexcept;

  /// The last output actually applied (V).
  double last_output() const noexcept { return last_u_.load(std::memory_order_relaxed); }
  /// Live counters (any thread, relaxed): samples without a measurement, commands clamped to
  /// [u_min, u_max], commands cut by the slew limit, last measurement contact (sample index).
  std::int64_t lost() const noexcept { return lost_.load(std::memory_order_relaxed); }
  std::int64_t clamped() const noexcept { return clamped_.load(std::memory_order_relaxed); }
  std::int64_t slewed() const noexcept { return slewed_.load(std::memory_order_relaxed); }
  std::int64_t last_contact_sample() const noexcept { return last_contact_.load(std::memory_order_relaxed); }

  StageIo& io() noexcept { return *io_; }
  const SafetyLimits& limits() const noexcept { return limits_; }

 private:
  void raise(const char* why) noexcept;
  double clamp_u(double u) const noexcept;

  std::unique_ptr<StageIo> io_;
  const SafetyLimits limits_;
  const double dt_;
  std::int64_t k_ = 0;
  std::int64_t deadline_ns_ = 0;
  std::int64_t round_trip_ns_ = -1;
  int consecutive_lost_ = 0;
  double last_x_;
  std::atomic<double> last_u_{0.0};
  std::atomic<const char*> fault_{nullptr};
  std::atomic<const char*> requested_{nullptr};
  std::atomic<std::int64_t> lost_{0}, clamped_{0}, slewed_{0}, last_contact_{-1};
  // ramp
  double ramp_from_ = 0.0;
  std::int64_t ramp_steps_ = 1, ramp_done_ = 0;
};

}  // namespace pealab::stages

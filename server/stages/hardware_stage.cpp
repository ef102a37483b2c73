#include "stages/hardware_stage.hpp"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <thread>

#include "realtime/monotonic_clock.hpp"

namespace pealab::stages {

namespace {
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
}

HardwareStage::HardwareStage(StageIo& io, const SafetyLimits& limits, double dt)
    : io_(io), limits_(limits), dt_(dt), last_x_(limits.x_min) {}

double HardwareStage::clamp_u(double u) const noexcept { return std::clamp(u, limits_.u_min, limits_.u_max); }

double HardwareStage::quantised(double u) const noexcept {
  const double q = io_.dac_within(u, limits_.u_min, limits_.u_max);
  return std::isfinite(q) ? q : last_u_.load(std::memory_order_relaxed);
}

void HardwareStage::reset(std::uint64_t seed, double u_hold) {
  seed_ = seed;
  u_hold_ = quantised(clamp_u(u_hold));
  const double from = quantised(limits_.safe_u);  // where the stage rests between runs
  const double step = limits_.max_slew * dt_;
  const double jump = std::abs(u_hold_ - from);
  pre_steps_ = jump <= step ? 0 : static_cast<std::int64_t>(std::ceil(jump / step - 1e-9));
  pre_done_ = 0;
  const auto post = static_cast<std::size_t>(std::ceil(limits_.ramp_time / dt_ - 1e-9)) + 1;
  roll_.pre_u.reserve(static_cast<std::size_t>(pre_steps_));
  roll_.pre_x.reserve(static_cast<std::size_t>(pre_steps_));
  roll_.post_u.reserve(post);
  roll_.post_x.reserve(post);
  k_.store(0, std::memory_order_relaxed);
  consecutive_lost_ = consecutive_mismatch_ = 0;
  fault_.store(nullptr, std::memory_order_release);
  start_u_ = pre_steps_ > 0 ? from : u_hold_;
  last_u_.store(start_u_, std::memory_order_relaxed);
  if (defer_begin_) return;
  // Begin is I/O, not the controller: the supervisor's watch pauses for it (the Experiment calls
  // the controller's reset right after, watched again).
  const bool watched = controller_since_.load(std::memory_order_acquire) != 0;
  leave_controller();
  begin_now();
  if (watched) enter_controller();
}

void HardwareStage::begin_now() {
  if (!io_begin()) throw std::runtime_error("the supervisor holds the stage's link (the controller did not return)");
  try {
    io_.begin(seed_, start_u_, dt_);
  } catch (...) {
    io_end();
    throw;
  }
  io_end();
}

void HardwareStage::raise(const char* why) noexcept {
  const char* none = nullptr;
  fault_.compare_exchange_strong(none, why, std::memory_order_acq_rel);  // the first reason stays
}

void HardwareStage::request_fault(const char* why) noexcept { requested_.store(why, std::memory_order_release); }

void HardwareStage::enter_controller() noexcept {
  controller_since_.store(std::max<std::int64_t>(1, realtime::monotonic_ns()), std::memory_order_release);
}

bool HardwareStage::io_begin() noexcept {
  int expected = kFree;
  return io_owner_.compare_exchange_strong(expected, kLoop, std::memory_order_acq_rel);
}

void HardwareStage::io_end() noexcept {
  int expected = kLoop;
  io_owner_.compare_exchange_strong(expected, kFree, std::memory_order_acq_rel);  // never undoes a take-over
}

bool HardwareStage::take_over(const char* why, std::int64_t wait_ns) noexcept {
  raise(why);
  const std::int64_t until = realtime::monotonic_ns() + wait_ns;
  for (;;) {
    int expected = kFree;
    if (io_owner_.compare_exchange_strong(expected, kSupervisor, std::memory_order_acq_rel)) return true;
    if (expected == kSupervisor) return true;
    if (realtime::monotonic_ns() > until) {
      io_owner_.store(kSupervisor, std::memory_order_release);  // a stuck I/O call: take it anyway
      return false;
    }
    std::this_thread::yield();
  }
}

IoSample HardwareStage::measure(Checks checks) noexcept {
  if (const char* why = requested_.load(std::memory_order_acquire)) raise(why);
  if (!io_begin()) return {};  // the supervisor holds the link: nothing is read any more
  const IoSample s = io_.read(k_.load(std::memory_order_relaxed), deadline_ns_);
  io_end();
  round_trip_ns_ = s.round_trip_ns;
  const std::int64_t k = k_.load(std::memory_order_relaxed);
  // A fault the far side reported counts even without this sample's measurement (it came in a
  // reply too late for its own sample).
  if (checks != Checks::kNone && s.far_fault) raise(s.far_fault);
  if (!s.ok) {
    lost_.store(lost_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // single writer
    if (checks != Checks::kNone && ++consecutive_lost_ >= limits_.max_lost)
      raise("link lost: no measurement for safety.max_lost consecutive samples");
    return s;
  }
  consecutive_lost_ = 0;
  last_contact_.store(k, std::memory_order_relaxed);
  if (checks == Checks::kNone) return s;
  // The far side's own word first (it explains what follows: a tripped watchdog also changes
  // the applied code), then what the reading itself shows.
  if (s.far_fault) {
    // raised above
  } else if (s.at_rail && checks == Checks::kRun) raise("measurement at the ADC rail");
  else if (!std::isfinite(s.x_um)) raise("measurement is not finite");
  else if (s.x_um < limits_.x_min || s.x_um > limits_.x_max) raise("measurement outside the safety window [x_min, x_max]");
  if (s.applied_code >= 0 && s.commanded_code >= 0 && std::llabs(s.applied_code - s.commanded_code) > 1) {
    if (++consecutive_mismatch_ >= limits_.max_lost)
      raise("far side: applied DAC code differs from the command (beyond one code for safety.max_lost samples)");
  } else {
    consecutive_mismatch_ = 0;
  }
  return s;
}

double HardwareStage::read() noexcept {
  const IoSample s = measure(Checks::kRun);
  const bool usable = s.ok && std::isfinite(s.x_um);
  if (usable) last_x_ = s.x_um;
  enter_controller();
  return last_x_;  // a lost or non-finite sample holds the last measurement (finite) for this sample
}

void HardwareStage::send(double u) noexcept {
  if (!io_begin()) return;  // the supervisor holds the link
  const double applied = io_.write(k_.load(std::memory_order_relaxed), u);
  io_end();
  last_u_.store(applied, std::memory_order_relaxed);
}

double HardwareStage::write(double u_cmd) noexcept {
  leave_controller();
  const double last = last_u_.load(std::memory_order_relaxed);
  double u = last;  // faulted: hold the last output until the post-roll takes over
  if (!fault_reason()) {
    u = std::isfinite(u_cmd) ? u_cmd : last;
    const double c = clamp_u(u);
    if (c != u) clamped_.store(clamped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    const double step = limits_.max_slew * dt_;
    u = std::clamp(c, last - step, last + step);
    if (u != c) slewed_.store(slewed_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    u = quantised(u);  // the clamp applies to the code actually sent
  }
  send(u);
  return last_u_.load(std::memory_order_relaxed);
}

void HardwareStage::advance(double, double) noexcept { k_.store(k_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed); }

double HardwareStage::true_position() const noexcept { return kNaN; }

double HardwareStage::dac(double u_cmd) const noexcept { return quantised(clamp_u(u_cmd)); }

bool HardwareStage::pre_roll_step() noexcept {
  if (pre_done_ >= pre_steps_) return true;
  const IoSample s = measure(Checks::kPreRoll);  // the reply to begin, then to each ramp command
  roll_.pre_x.push_back(s.ok ? s.x_um : kNaN);  // reserved in reset(): no allocation
  if (fault_reason()) {
    roll_.pre_u.push_back(last_u_.load(std::memory_order_relaxed));
    pre_steps_ = pre_done_;  // over: the post-roll takes the output back
    return true;
  }
  ++pre_done_;
  const double from = quantised(limits_.safe_u);
  const double f = static_cast<double>(pre_done_) / static_cast<double>(pre_steps_);
  send(pre_done_ == pre_steps_ ? u_hold_ : quantised(from + (u_hold_ - from) * f));
  roll_.pre_u.push_back(last_u_.load(std::memory_order_relaxed));
  k_.store(k_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  if (pre_done_ < pre_steps_) return false;
  // At u_hold now: the far side begins the run again there, so it starts from rest at the held
  // voltage (a lockstep emulator then equals the simulation bit for bit). Same code: no jump.
  if (io_begin()) {
    try {
      io_.begin(seed_, u_hold_, dt_);
    } catch (...) {
      raise("pre-roll: the far side did not acknowledge the run's begin at the hold voltage");
    }
    io_end();
  }
  k_.store(0, std::memory_order_relaxed);
  consecutive_lost_ = consecutive_mismatch_ = 0;
  return true;
}

void HardwareStage::ramp_to_safe() noexcept {
  ramp_from_ = last_u_.load(std::memory_order_relaxed);
  ramp_steps_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(limits_.ramp_time / dt_ - 1e-9)));
  ramp_done_ = 0;
}

bool HardwareStage::ramp_step() noexcept {
  if (ramp_done_ >= ramp_steps_) return true;
  const IoSample s = measure(Checks::kNone);  // the reply to the previous command (lockstep); not judged
  if (roll_.post_x.size() < roll_.post_x.capacity()) {
    roll_.post_x.push_back(s.ok ? s.x_um : kNaN);
  }
  ++ramp_done_;
  // Linear from the last output to safe_u: u_i = u_0 + (safe_u - u_0) i / n, exactly safe_u at i = n.
  const double f = static_cast<double>(ramp_done_) / static_cast<double>(ramp_steps_);
  const double u = ramp_done_ == ramp_steps_ ? limits_.safe_u : ramp_from_ + (limits_.safe_u - ramp_from_) * f;
  send(quantised(clamp_u(u)));
  if (roll_.post_u.size() < roll_.post_u.capacity()) roll_.post_u.push_back(last_u_.load(std::memory_order_relaxed));
  k_.store(k_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  return ramp_done_ >= ramp_steps_;
}

}  // namespace pealab::stages

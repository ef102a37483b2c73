#include "stages/hardware_stage.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace pealab::stages {

HardwareStage::HardwareStage(std::unique_ptr<StageIo> io, const SafetyLimits& limits, double dt)
    : io_(std::move(io)), limits_(limits), dt_(dt), last_x_(limits.x_min) {}

double HardwareStage::clamp_u(double u) const noexcept { return std::clamp(u, limits_.u_min, limits_.u_max); }

void HardwareStage::reset(std::uint64_t seed, double u_hold) {
  const double u = clamp_u(u_hold);
  io_->begin(seed, u, dt_);
  last_u_.store(io_->dac(u), std::memory_order_relaxed);
  k_ = 0;
  consecutive_lost_ = 0;
  fault_.store(nullptr, std::memory_order_release);
}

void HardwareStage::raise(const char* why) noexcept {
  const char* none = nullptr;
  fault_.compare_exchange_strong(none, why, std::memory_order_acq_rel);  // the first reason stays
}

void HardwareStage::request_fault(const char* why) noexcept { requested_.store(why, std::memory_order_release); }

double HardwareStage::read() noexcept {
  if (const char* why = requested_.load(std::memory_order_acquire)) raise(why);
  const IoSample s = io_->read(k_, deadline_ns_);
  round_trip_ns_ = s.round_trip_ns;
  if (!s.ok) {
    lost_.store(lost_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);  // single writer
    if (++consecutive_lost_ >= limits_.max_lost) raise("link lost: no measurement for safety.max_lost consecutive samples");
    return last_x_;  // hold the last measurement (finite) for this sample
  }
  consecutive_lost_ = 0;
  last_contact_.store(k_, std::memory_order_relaxed);
  if (!std::isfinite(s.x_um)) {
    raise("measurement is not finite");
    return last_x_;
  }
  if (s.x_um < limits_.x_min || s.x_um > limits_.x_max) raise("measurement outside the safety window [x_min, x_max]");
  last_x_ = s.x_um;
  return s.x_um;
}

double HardwareStage::write(double u_cmd) noexcept {
  const double last = last_u_.load(std::memory_order_relaxed);
  double u = last;  // faulted: hold the last output until the ramp takes over
  if (!fault_reason()) {
    u = std::isfinite(u_cmd) ? u_cmd : last;
    const double c = clamp_u(u);
    if (c != u) clamped_.store(clamped_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    const double step = limits_.max_slew * dt_;
    u = std::clamp(c, last - step, last + step);
    if (u != c) slewed_.store(slewed_.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  const double applied = io_->write(k_, u);
  last_u_.store(applied, std::memory_order_relaxed);
  return applied;
}

void HardwareStage::advance(double, double) noexcept { ++k_; }

double HardwareStage::true_position() const noexcept { return std::numeric_limits<double>::quiet_NaN(); }

double HardwareStage::dac(double u_cmd) const noexcept { return io_->dac(clamp_u(u_cmd)); }

void HardwareStage::ramp_to_safe() noexcept {
  ramp_from_ = last_u_.load(std::memory_order_relaxed);
  ramp_steps_ = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(limits_.ramp_time / dt_ - 1e-9)));
  ramp_done_ = 0;
}

bool HardwareStage::ramp_step() noexcept {
  if (ramp_done_ >= ramp_steps_) return true;
  const IoSample s = io_->read(k_, deadline_ns_);  // the reply to the previous command (lockstep)
  round_trip_ns_ = s.round_trip_ns;
  if (s.ok) last_contact_.store(k_, std::memory_order_relaxed);
  ++ramp_done_;
  // Linear from the last output to safe_u: u_i = u_0 + (safe_u - u_0) i / n, exactly safe_u at i = n.
  const double f = static_cast<double>(ramp_done_) / static_cast<double>(ramp_steps_);
  const double u = ramp_done_ == ramp_steps_ ? limits_.safe_u : ramp_from_ + (limits_.safe_u - ramp_from_) * f;
  last_u_.store(io_->write(k_, clamp_u(u)), std::memory_order_relaxed);
  ++k_;
  return ramp_done_ >= ramp_steps_;
}

}  // namespace pealab::stages

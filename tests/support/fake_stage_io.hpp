#pragma once
// FakeStageIo: a deterministic StageIo for tests of the safety layer. Its "stage" is static:
// x = gain * u of the last command (um), unless a script says otherwise: samples from `drop_from`
// on bring no measurement, sample `nan_at` measures NaN, and `x_override` replaces x from
// `override_from` on; from `fault_from` on each reply carries `far_fault`, from `rail_from` on
// it reads at the ADC's rail, and from `mismatch_from` on the far side applies another code
// than the one commanded. Every command (and the begins and safe commands) is recorded.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include "stages/stage_io.hpp"

namespace pealab::testing {

class FakeStageIo final : public stages::StageIo {
 public:
  double gain = 1.0;             // um per V
  std::int64_t drop_from = -1;   // -1: never
  std::int64_t nan_at = -1;
  std::int64_t override_from = -1;
  double x_override = 0.0;
  bool fail_open = false;
  double quantum = 0.0;          // DAC step (V); 0 = exact
  std::int64_t fault_from = -1;
  const char* far_fault = "far side: watchdog tripped, output safe";
  std::int64_t rail_from = -1;
  std::int64_t mismatch_from = -1;
  bool answer_safe = true;       // hold_safe() is confirmed

  std::vector<double> commands;  // every write, in order
  std::vector<std::int64_t> command_samples;
  std::vector<double> begins;    // u_hold of every begin, in order
  std::vector<double> safes;     // every hold_safe, in order
  std::vector<double> wire;      // everything sent, in order: begins, commands and safes
  std::int64_t reads = 0;
  bool opened = false, began = false, closed = false;
  double u_hold = std::numeric_limits<double>::quiet_NaN();

  void open() override {
    if (fail_open) throw std::runtime_error("fake: cannot open /dev/fake0: No such file or directory");
    opened = true;
  }
  void begin(std::uint64_t, double hold, double) override {
    began = true;
    u_hold = hold;
    u_ = dac(hold);
    begins.push_back(u_);
    wire.push_back(u_);
  }
  stages::IoSample read(std::int64_t k, std::int64_t) noexcept override {
    ++reads;
    stages::IoSample s;
    if (drop_from >= 0 && k >= drop_from) {
      ++counters_.lost;
      return s;
    }
    s.ok = true;
    s.round_trip_ns = 1000;
    s.x_um = k == nan_at ? std::numeric_limits<double>::quiet_NaN()
                         : (override_from >= 0 && k >= override_from ? x_override : gain * u_);
    if (fault_from >= 0 && k >= fault_from) s.far_fault = far_fault;
    s.at_rail = rail_from >= 0 && k >= rail_from;
    s.commanded_code = code(u_);
    s.applied_code = mismatch_from >= 0 && k >= mismatch_from ? s.commanded_code + 2 : s.commanded_code;
    ++counters_.received;
    return s;
  }
  double write(std::int64_t k, double u) noexcept override {
    u_ = dac(u);
    commands.push_back(u_);
    command_samples.push_back(k);
    wire.push_back(u_);
    ++counters_.sent;
    return u_;
  }
  double dac(double u) const noexcept override { return quantum > 0 ? std::round(u / quantum) * quantum : u; }
  double dac_within(double u, double lo, double hi) const noexcept override {
    double v = dac(u);
    if (quantum > 0) {
      while (v > hi) v -= quantum;
      while (v < lo) v += quantum;
    } else {
      v = std::clamp(v, lo, hi);
    }
    return v >= lo && v <= hi ? v : std::numeric_limits<double>::quiet_NaN();
  }
  std::optional<stages::IoSample> hold_safe(double u, double) noexcept override {
    u_ = dac(u);
    safes.push_back(u_);
    wire.push_back(u_);
    if (!answer_safe) return std::nullopt;
    stages::IoSample s;
    s.ok = true;
    s.x_um = gain * u_;
    s.commanded_code = s.applied_code = code(u_);
    return s;
  }
  stages::IoCounters counters() const noexcept override { return counters_; }
  void close() noexcept override { closed = true; }
  std::string describe() const override { return "fake"; }

 private:
  std::int64_t code(double u) const noexcept { return quantum > 0 ? std::llround(u / quantum) : std::llround(u * 1e6); }
  double u_ = 0.0;
  stages::IoCounters counters_;
};

}  // namespace pealab::testing

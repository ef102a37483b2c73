#pragma once
// FakeStageIo: a deterministic StageIo for tests of the safety layer. Its "stage" is static:
// x = gain * u of the last command (um), unless a script says otherwise: samples from `drop_from`
// on bring no measurement, sample `nan_at` measures NaN, and `x_override` replaces x from
// `override_from` on. Every command it receives is recorded.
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

  std::vector<double> commands;  // every write, in order
  std::vector<std::int64_t> command_samples;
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
    u_ = hold;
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
    ++counters_.received;
    return s;
  }
  double write(std::int64_t k, double u) noexcept override {
    u_ = dac(u);
    commands.push_back(u_);
    command_samples.push_back(k);
    ++counters_.sent;
    return u_;
  }
  double dac(double u) const noexcept override { return quantum > 0 ? std::round(u / quantum) * quantum : u; }
  stages::IoCounters counters() const noexcept override { return counters_; }
  void close() noexcept override { closed = true; }
  std::string describe() const override { return "fake"; }

 private:
  double u_ = 0.0;
  stages::IoCounters counters_;
};

}  // namespace pealab::testing

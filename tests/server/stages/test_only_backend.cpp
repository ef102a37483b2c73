// A stage backend that exists only in the tests that link this file: one source file, registered
// the way built-ins are (a descriptor), touching no other file. `loopback` is a static stage in
// memory: x = offset_um + gain * u of the last command. The tests check that every layer (the
// stages-file parser, GET /api/stages, runs, the e-stop) picks it up from the registry, and use
// its control block to make the far side misbehave.
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <mutex>
#include <vector>

#include "stages/stage_backend.hpp"
#include "test_only_backend.hpp"

namespace pealab::testing {

LoopbackControl& loopback_control() {
  static LoopbackControl c;
  return c;
}

namespace {

using nlohmann::json;
using stages::SettingField;
using K = SettingField::Kind;
using P = SettingField::Presence;

constexpr std::array<std::string_view, 2> kShapes{"static", "lag"};
constexpr std::array<SettingField, 3> kFields{{
    {"gain", K::kNumber, P::kDefault, "um/V", 0.01, 100.0, 1.0, "", {}, "x = offset_um + gain u"},
    {"channels", K::kInteger, P::kDefault, "", 1, 4, 1, "", {}, "a setting of another kind (unused)"},
    {"shape", K::kString, P::kDefault, "", 0, 16, 0, "static", kShapes, "a string setting with choices (unused)"},
}};

struct Settings final : stages::BackendSettings {
  double gain = 1.0;
  std::int64_t channels = 1;
  std::string shape;
};

class LoopbackStageIo final : public stages::StageIo {
 public:
  LoopbackStageIo(const Settings& s, const stages::Calibration& c) : gain_(s.gain), offset_(c.offset_um) {}
  void open() override {
    LoopbackControl& ctl = loopback_control();
    if (ctl.fail_open.load()) throw std::runtime_error("loopback: cannot open (test)");
    ctl.opens.fetch_add(1);
  }
  void begin(std::uint64_t, double u_hold, double) override {
    u_ = dac(u_hold);
    k_ = 0;
    counters_ = {};
    log(u_);
  }
  stages::IoSample read(std::int64_t k, std::int64_t) noexcept override {
    LoopbackControl& ctl = loopback_control();
    stages::IoSample s;
    if (ctl.drop_from.load() >= 0 && k >= ctl.drop_from.load()) {
      ++counters_.lost;
      return s;
    }
    s.ok = true;
    s.round_trip_ns = 1000;
    s.x_um = offset_ + gain_ * u_;
    if (ctl.fault_from.load() >= 0 && k >= ctl.fault_from.load()) s.far_fault = "far side: watchdog tripped, output safe";
    s.at_rail = ctl.rail_from.load() >= 0 && k >= ctl.rail_from.load();
    s.commanded_code = code(u_);
    s.applied_code = ctl.mismatch_from.load() >= 0 && k >= ctl.mismatch_from.load() ? s.commanded_code + 5 : s.commanded_code;
    ++counters_.received;
    return s;
  }
  double write(std::int64_t, double u) noexcept override {
    u_ = dac(u);
    ++counters_.sent;
    log(u_);
    return u_;
  }
  double dac(double u) const noexcept override { return std::round(u / kLsb) * kLsb; }
  double dac_within(double u, double lo, double hi) const noexcept override {
    double v = dac(u);
    while (v > hi) v -= kLsb;
    while (v < lo) v += kLsb;
    return v;
  }
  std::optional<stages::IoSample> hold_safe(double u, double) noexcept override {
    LoopbackControl& ctl = loopback_control();
    u_ = dac(u);
    log(u_);
    ctl.safes.fetch_add(1);
    if (ctl.silent.load()) return std::nullopt;
    stages::IoSample s;
    s.ok = true;
    s.x_um = offset_ + gain_ * u_;
    s.commanded_code = s.applied_code = code(u_);
    if (ctl.idle_fault.load()) s.far_fault = "far side: fault reported (status bit 6)";
    return s;
  }
  stages::IoCounters counters() const noexcept override { return counters_; }
  void close() noexcept override {}
  std::string describe() const override { return "loopback"; }

 private:
  static constexpr double kLsb = 10.0 / 65535.0;
  static std::int64_t code(double u) noexcept { return std::llround(u / kLsb); }
  static void log(double u) {
    LoopbackControl& ctl = loopback_control();
    std::lock_guard lock(ctl.mutex);
    ctl.wire.push_back(u);
  }
  double gain_, offset_;
  double u_ = 0.0;
  std::int64_t k_ = 0;
  stages::IoCounters counters_;
};

std::shared_ptr<const stages::BackendSettings> parse(const json& f, const std::string&) {
  auto s = std::make_shared<Settings>();
  s->gain = f.at("gain").get<double>();
  s->channels = f.at("channels").get<std::int64_t>();
  s->shape = f.at("shape").get<std::string>();
  return s;
}

json to_json(const stages::BackendSettings& b) {
  const auto& s = static_cast<const Settings&>(b);
  return {{"gain", s.gain}, {"channels", s.channels}, {"shape", s.shape}};
}

std::unique_ptr<stages::StageIo> make_io(const stages::BackendSettings& b, const stages::Calibration& c) {
  return std::make_unique<LoopbackStageIo>(static_cast<const Settings&>(b), c);
}

const stages::StageBackendRegistrar kRegistrar{
    {"loopback", "Loopback (tests only)", "a static stage in memory: x = offset + gain u (tests only)", kFields, &parse,
     &to_json, &make_io}};

}  // namespace
}  // namespace pealab::testing

// A controller that exists only in registry_layers_test: one source file, registered the way
// built-ins are (a ControllerRegistrar), touching no other file. The test checks that every
// layer (JSON edge, CLI parse, API listing and schema, OpenAPI, runs, live tuning, tuning
// space, suite labels) picks it up from the registry.
#include "control/controller.hpp"

namespace pealab {
namespace {

/// u = u_hold + gain (xd - x) + bias: a proportional loop around the held voltage.
class TestGain final : public Controller {
 public:
  enum Param : std::size_t { kGain, kBias, kLo, kHi, kCount };
  explicit TestGain(std::span<const double> v) : Controller(v) {}
  std::string_view type() const noexcept override { return "test_gain"; }
  ParamSchema schema() const noexcept override;
  std::span<const std::string_view> internal_names() const noexcept override;
  void reset(double, double u_hold) override { u_hold_ = u_hold; }
  double step(const Measurement& y, const Setpoint& r) noexcept override {
    internals_[0] = p(kGain) * (r.xd - y.x);
    return u_hold_ + internals_[0] + p(kBias);
  }
  std::span<const double> internals() const noexcept override { return internals_; }

 private:
  double u_hold_ = 0.0;
  std::array<double, 1> internals_{};
};

constexpr std::array<ParamSpec, TestGain::kCount> kSchema{{
    {"gain", "V/um", 0.2, 0.0, 5.0, "proportional gain"},
    {"bias", "V", 0.0, -1.0, 1.0, "constant offset"},
    {"lo", "V", 0.0, -10.0, 10.0, "range low end"},
    {"hi", "V", 10.0, -10.0, 10.0, "range high end"},
}};
constexpr std::array<std::string_view, 1> kNames{"u_p"};
constexpr std::array<SignalSpec, 1> kSignals{{{"u_p", "V", "u", "proportional part"}}};
constexpr std::array<TuneDim, 1> kTuning{{{"gain", 0.01, 2.0, true}}};
constexpr std::array<PresetValue, 1> kSoft{{{"gain", 0.05}}};
constexpr std::array<PresetSpec, 1> kPresets{{{"soft", "a gentle gain", kSoft}}};

ParamSchema TestGain::schema() const noexcept { return kSchema; }
std::span<const std::string_view> TestGain::internal_names() const noexcept { return kNames; }

std::optional<ParamError> validate(std::span<const double> v) {
  if (v[TestGain::kHi] > v[TestGain::kLo]) return std::nullopt;
  return ParamError{"hi", "must be greater than lo"};
}

const ControllerRegistrar kRegistrar{{
    {"test_gain", "Test gain", "proportional control around the held voltage (test only)", kSchema, kSignals,
     kTuning, kPresets, &validate, 50},
    &make_controller_of<TestGain>, "", ""}};  // built in: no plugin file

}  // namespace
}  // namespace pealab

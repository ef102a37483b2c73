// Careless controller plugins for the hazard tests (hazards_test.py), one per HAZARD_PLUGIN_KIND:
//   1 test_throw42_create: create() throws the int 42 (not a std::exception)
//   2 test_throw42_step:   step() throws the int 42 at sample 200
//   3 test_hang_step:      step() never returns from sample 200 on (a busy loop)
// Until then each is proportional control around the hold voltage.
#include <array>
#include <atomic>

#include "control/plugin_api.hpp"

namespace {
using namespace pealab;

constexpr std::array<ParamSpec, 1> kSchema{{{"gain", "V/um", 0.3, 0.0, 10.0, "proportional gain"}}};
constexpr std::array<SignalSpec, 1> kSignals{{{"count", "-", "", "samples so far"}}};

class Careless final : public PluginController {
 public:
  explicit Careless(std::span<const double> v) : gain_(v[0]) {}
  void reset(double, double u_hold) override {
    u_ = u_hold;
    count_[0] = 0;
  }
  double step(const Measurement& y, const Setpoint& r) override {
    if (++count_[0] >= 200) {
#if HAZARD_PLUGIN_KIND == 2
      throw 42;
#elif HAZARD_PLUGIN_KIND == 3
      static std::atomic<long> spins{0};
      for (;;) spins.fetch_add(1, std::memory_order_relaxed);  // hangs: never returns
#endif
    }
    return u_ + gain_ * (r.xd - y.x);
  }
  std::span<const double> internals() const override { return count_; }
  void set_params(std::span<const double> v) override { gain_ = v[0]; }

 private:
  double gain_, u_ = 0.0;
  std::array<double, 1> count_{};
};

std::unique_ptr<PluginController> create(std::span<const double> v) {
#if HAZARD_PLUGIN_KIND == 1
  if (v.size() < 1000) throw 42;  // always: a non-std exception out of create
#endif
  return std::make_unique<Careless>(v);
}

#if HAZARD_PLUGIN_KIND == 1
#define TYPE_NAME "test_throw42_create"
#elif HAZARD_PLUGIN_KIND == 2
#define TYPE_NAME "test_throw42_step"
#else
#define TYPE_NAME "test_hang_step"
#endif

const std::array<PluginDescriptor, 1> kDescriptors{{
    {{TYPE_NAME, "Careless test plugin", "throws 42 or hangs on purpose (hazard tests only)", kSchema, kSignals, {}, {},
      nullptr, 100},
     &create},
}};
}  // namespace

PEALAB_PLUGIN("hazard_" TYPE_NAME, kDescriptors)

// Plugins for tests/server/plugins/plugins_test.py and the stage safety tests, one per
// TEST_PLUGIN_KIND: a good one whose step throws after 100 samples (or in reset), the refused
// kinds (wrong ABI, duplicate type, a default out of range; no_entry is built without the entry
// point), one that throws a non-std exception (`throw 42`) in create or in step, and one whose
// step does not return.
#include <array>
#include <chrono>
#include <stdexcept>
#include <thread>

#include "control/plugin_api.hpp"

namespace {
using namespace pealab;

constexpr std::array<ParamSpec, 1> kSchema{{
#if TEST_PLUGIN_KIND == 4  // bad_schema
    {"gain", "V/um", 50.0, 0.0, 10.0, "proportional gain (default out of range on purpose)"},
#else
    {"gain", "V/um", 0.5, 0.0, 10.0, "proportional gain"},
#endif
}};
constexpr std::array<SignalSpec, 1> kSignals{{{"count", "-", "", "samples so far"}}};
// A search space, so a tuning job can meet the throw too.
constexpr std::array<TuneDim, 1> kTuning{{{"gain", 0.1, 2.0, true}}};

class Thrower final : public PluginController {
 public:
  explicit Thrower(std::span<const double> v) : gain_(v[0]) {}
  void reset(double, double u_hold) override {
#if TEST_PLUGIN_KIND == 5  // throw_reset
    throw std::runtime_error("reset refuses on purpose");
#endif
    u_ = u_hold;
    count_[0] = 0;
  }
  double step(const Measurement& y, const Setpoint& r) override {
    if (++count_[0] > 100) throw std::runtime_error("step 101 throws on purpose");
    return u_ + gain_ * (r.xd - y.x);
  }
  std::span<const double> internals() const override { return count_; }
  void set_params(std::span<const double> v) override { gain_ = v[0]; }

 private:
  double gain_, u_ = 0.0;
  std::array<double, 1> count_{};
};

std::unique_ptr<PluginController> create(std::span<const double> v) { return std::make_unique<Thrower>(v); }

#if TEST_PLUGIN_KIND == 3  // duplicate
#define TYPE_NAME "pid_dob"
#elif TEST_PLUGIN_KIND == 5
#define TYPE_NAME "test_throw_reset"
#else
#define TYPE_NAME "test_throws"
#endif

const std::array<PluginDescriptor, 1> kDescriptors{{
    {{TYPE_NAME, "Test thrower", "proportional control that throws at step 101 (tests only)", kSchema, kSignals,
      kTuning, {}, nullptr, 100},
     &create},
}};
}  // namespace

#if TEST_PLUGIN_KIND == 7  // throw42: `throw 42` in create (test_throw42_create) or in step after `after` samples
namespace {
constexpr std::array<ParamSpec, 1> kAfter{{{"after", "-", 100, 0, 1e9, "samples before step throws"}}};
constexpr std::array<SignalSpec, 0> kNone{};
class Throw42 final : public PluginController {
 public:
  explicit Throw42(std::span<const double> v) : after_(static_cast<long>(v[0])) {}
  void reset(double, double u_hold) override { u_ = u_hold; }
  double step(const Measurement&, const Setpoint&) override {
    if (++n_ > after_) throw 42;
    return u_;
  }
  std::span<const double> internals() const override { return {}; }
  void set_params(std::span<const double> v) override { after_ = static_cast<long>(v[0]); }

 private:
  long after_, n_ = 0;
  double u_ = 0.0;
};
std::unique_ptr<PluginController> create_throws(std::span<const double>) { throw 42; }
std::unique_ptr<PluginController> create_steps(std::span<const double> v) { return std::make_unique<Throw42>(v); }
const std::array<PluginDescriptor, 2> kThrow42{{
    {{"test_throw42_create", "Test throw 42 in create", "throws the int 42 from create (tests only)", kAfter, kNone,
      {}, {}, nullptr, 100},
     &create_throws},
    {{"test_throw42_step", "Test throw 42 in step", "holds u_hold, then throws the int 42 from step (tests only)",
      kAfter, kNone, {}, {}, nullptr, 100},
     &create_steps},
}};
}  // namespace
PEALAB_PLUGIN("test_throw42", kThrow42)
#elif TEST_PLUGIN_KIND == 8  // hang: step does not return after `after` samples (sleeping, or spinning)
namespace {
constexpr std::array<ParamSpec, 2> kHang{{{"after", "-", 100, 0, 1e9, "samples before step stops returning"},
                                          {"spin", "-", 0, 0, 1, "1: loop on the CPU; 0: loop asleep"}}};
constexpr std::array<SignalSpec, 0> kNone{};
class Hang final : public PluginController {
 public:
  explicit Hang(std::span<const double> v) : after_(static_cast<long>(v[0])), spin_(v[1] > 0.5) {}
  void reset(double, double u_hold) override { u_ = u_hold; }
  double step(const Measurement&, const Setpoint&) override {
    if (++n_ > after_) {
      volatile unsigned long x = 0;
      for (;;) {  // never returns
        if (spin_) ++x;
        else std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    }
    return u_;
  }
  std::span<const double> internals() const override { return {}; }
  void set_params(std::span<const double>) override {}

 private:
  long after_, n_ = 0;
  bool spin_;
  double u_ = 0.0;
};
std::unique_ptr<PluginController> create_hang(std::span<const double> v) { return std::make_unique<Hang>(v); }
const std::array<PluginDescriptor, 1> kHangs{{
    {{"test_hang", "Test hang", "holds u_hold, then never returns from step (tests only)", kHang, kNone, {}, {},
      nullptr, 100},
     &create_hang},
}};
}  // namespace
PEALAB_PLUGIN("test_hang", kHangs)
#elif TEST_PLUGIN_KIND == 2  // bad_abi
extern "C" __attribute__((visibility("default"))) const pealab_plugin* pealab_plugin_entry(void) {
  static const pealab_plugin p{PEALAB_PLUGIN_ABI_VERSION + 41, sizeof(PluginDescriptor), "bad_abi", 1, kDescriptors.data()};
  return &p;
}
#elif TEST_PLUGIN_KIND == 6  // no_entry
extern "C" __attribute__((visibility("default"))) int not_the_entry_point(void) { return static_cast<int>(kDescriptors.size()); }
#else
PEALAB_PLUGIN("test_plugin", kDescriptors)
#endif

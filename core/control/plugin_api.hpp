#pragma once
// The plugin ABI (the SDK's one entry point). A plugin is a shared library that exports
//   extern "C" const pealab_plugin* pealab_plugin_entry(void);
// returning its controller descriptors and PEALAB_PLUGIN_ABI_VERSION. `pealab serve --plugins DIR`
// and `pealab run --plugin PATH` load it (dlopen RTLD_NOW | RTLD_LOCAL), check every descriptor
// with check_descriptor() and register it next to the built-ins. Plugins run inside the server
// process: they are trusted code. Build them against the same SDK version (the descriptors are
// C++ structs; abi_version and descriptor_size catch a mismatched header).
#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>

#include "control/controller.hpp"

/// Bumped whenever ControllerText, PluginDescriptor or PluginController change layout.
#define PEALAB_PLUGIN_ABI_VERSION 1u

namespace pealab {

/// A controller implemented in a plugin. Unlike Controller::step, `step` here may throw: the
/// server wraps every plugin controller in an adapter (PluginAdapter) that catches at the
/// boundary and ends the run as `failed` with the reason. Same real-time rules otherwise: step
/// should not allocate, lock, log or read a clock.
class PluginController {
 public:
  virtual ~PluginController() = default;
  /// Setup: sample time dt (s) and the voltage the stage rests at. May throw (the run fails).
  virtual void reset(double dt, double u_hold) = 0;
  /// One control step: the commanded voltage (V). May throw (the run fails); non-finite = diverged.
  virtual double step(const Measurement& y, const Setpoint& r) = 0;
  /// Current internal signals, in the order of the descriptor's `signals`.
  virtual std::span<const double> internals() const = 0;
  /// Live tuning: the full new parameter vector (schema order), already checked.
  virtual void set_params(std::span<const double> values) = 0;
};

/// A plugin's controller type: the same description as a built-in, and its factory.
struct PluginDescriptor : ControllerText {
  /// Builds an instance from checked parameter values (schema order). May throw.
  std::unique_ptr<PluginController> (*create)(std::span<const double> values) = nullptr;
};

}  // namespace pealab

extern "C" {
/// What pealab_plugin_entry() returns (static storage in the plugin; never freed).
struct pealab_plugin {
  std::uint32_t abi_version;     ///< PEALAB_PLUGIN_ABI_VERSION the plugin was built with
  std::uint32_t descriptor_size; ///< sizeof(pealab::PluginDescriptor) the plugin was built with
  const char* name;              ///< e.g. "pi_prandtl_ishlinskii"
  std::size_t count;             ///< number of descriptors
  const pealab::PluginDescriptor* controllers;
};
/// The entry point's type; its symbol name is "pealab_plugin_entry".
typedef const pealab_plugin* (*pealab_plugin_entry_fn)(void);
}

/// Defines the entry point of a plugin: PEALAB_PLUGIN("name", kDescriptors) with kDescriptors a
/// std::array<pealab::PluginDescriptor, N> at namespace scope.
#define PEALAB_PLUGIN(plugin_name, descriptors)                                                    \
  extern "C" __attribute__((visibility("default"))) const pealab_plugin* pealab_plugin_entry(void) { \
    static const pealab_plugin p{PEALAB_PLUGIN_ABI_VERSION,                                        \
                                 static_cast<std::uint32_t>(sizeof(pealab::PluginDescriptor)),     \
                                 plugin_name, (descriptors).size(), (descriptors).data()};         \
    return &p;                                                                                      \
  }

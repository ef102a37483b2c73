#include "control/plugin_adapter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

namespace pealab {

PluginAdapter::PluginAdapter(const ControllerDescriptor& d, std::unique_ptr<PluginController> inner,
                             std::span<const double> values)
    : Controller(values), d_(d), inner_(std::move(inner)), internals_(d.signals.size(), 0.0) {
  if (!inner_) throw std::invalid_argument("plugin controller '" + std::string(d.type) + "': create returned null");
  for (const auto& s : d.signals) names_.push_back(s.name);
}

void PluginAdapter::fail(const char* where, const char* what) noexcept {
  if (fault_[0]) return;  // the first fault is the reason
  std::snprintf(fault_.data(), fault_.size(), "plugin controller '%.*s' (%s) threw in %s: %s",
                static_cast<int>(d_.type.size()), d_.type.data(),
                d_.plugin_file.empty() ? "built in" : d_.plugin_file.c_str(), where, what);
}

void PluginAdapter::reset(double dt, double u_hold) {
  fault_[0] = '\0';
  std::fill(internals_.begin(), internals_.end(), 0.0);
  try {
    inner_->reset(dt, u_hold);
  } catch (const std::exception& e) {
    throw std::runtime_error("plugin controller '" + std::string(d_.type) + "' threw in reset: " + e.what());
  } catch (...) {
    throw std::runtime_error("plugin controller '" + std::string(d_.type) +
                             "' threw in reset: an exception that is not a std::exception");
  }
}

double PluginAdapter::step(const Measurement& y, const Setpoint& r) noexcept {
  if (fault_[0]) return NAN;
  try {
    const double u = inner_->step(y, r);
    const auto in = inner_->internals();
    const std::size_t n = std::min(in.size(), internals_.size());
    std::copy_n(in.begin(), n, internals_.begin());
    return u;
  } catch (const std::exception& e) {
    fail("step", e.what());
  } catch (...) {
    fail("step", "an exception that is not a std::exception");
  }
  return NAN;
}

void PluginAdapter::on_params_changed() noexcept {
  try {
    inner_->set_params(params());
  } catch (const std::exception& e) {
    fail("set_params", e.what());
  } catch (...) {
    fail("set_params", "an exception that is not a std::exception");
  }
}

ControllerDescriptor PluginAdapter::wrap(const PluginDescriptor& pd, std::string file, std::string sha256) {
  ControllerDescriptor d;
  static_cast<ControllerText&>(d) = pd;
  d.plugin_file = std::move(file);
  d.plugin_sha256 = std::move(sha256);
  const std::string type(pd.type);
  auto create = pd.create;
  // The registry entry outlives every run (entries are never moved or freed); it is found by type
  // when building, since the descriptor being wrapped here is not the stored one yet.
  d.create = [create, type](std::span<const double> v) -> std::unique_ptr<Controller> {
    const ControllerDescriptor* self = find_controller(type);
    if (!self) throw std::logic_error("plugin controller '" + type + "' is not registered");
    std::unique_ptr<PluginController> inner;
    try {
      inner = create(v);
    } catch (const std::exception& e) {
      throw std::runtime_error("plugin controller '" + type + "' threw in create: " + e.what());
    } catch (...) {  // `throw 42`: nothing may cross the boundary but a std::exception naming it
      throw std::runtime_error("plugin controller '" + type +
                               "' threw in create: an exception that is not a std::exception");
    }
    return std::make_unique<PluginAdapter>(*self, std::move(inner), v);
  };
  return d;
}

}  // namespace pealab

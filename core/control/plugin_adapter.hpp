#pragma once
// PluginAdapter: a plugin's controller seen through the (noexcept) Controller interface. It
// catches whatever the plugin throws at the boundary, std::exception or not (`throw 42`): in
// create and reset() it turns it into a std::runtime_error naming the plugin and the call
// (set-up: the run fails before it starts), in step() and live tuning it records the reason
// (fault()), returns NaN and stays failed, so every caller ends the run `failed` with it.
#include <array>
#include <memory>
#include <string>
#include <vector>

#include "control/plugin_api.hpp"

namespace pealab {

class PluginAdapter final : public Controller {
 public:
  /// `d` must outlive the adapter (registry entries do); `inner` built from `values`.
  PluginAdapter(const ControllerDescriptor& d, std::unique_ptr<PluginController> inner, std::span<const double> values);

  std::string_view type() const noexcept override { return d_.type; }
  ParamSchema schema() const noexcept override { return d_.schema; }
  std::span<const std::string_view> internal_names() const noexcept override { return names_; }
  void reset(double dt, double u_hold) override;
  double step(const Measurement& y, const Setpoint& r) noexcept override;
  std::span<const double> internals() const noexcept override { return internals_; }
  const char* fault() const noexcept override { return fault_[0] ? fault_.data() : nullptr; }

  /// Registry entry for a plugin descriptor loaded from `file` (hex SHA-256 `sha256`).
  static ControllerDescriptor wrap(const PluginDescriptor& pd, std::string file, std::string sha256);

 protected:
  void on_params_changed() noexcept override;

 private:
  void fail(const char* where, const char* what) noexcept;

  const ControllerDescriptor& d_;
  std::unique_ptr<PluginController> inner_;
  std::vector<std::string_view> names_;
  std::vector<double> internals_;  // sized once (signals); copied after each step
  std::array<char, 512> fault_{};
};

}  // namespace pealab

#pragma once
#include "control/controller.hpp"

namespace pealab {

/// Open loop: u = xd * k / a, the static inverse of the nominal gain (plant-and-paper.md §4).
/// The DAC clamps to its range.
class OpenLoop final : public Controller {
 public:
  enum Param : std::size_t { kK, kA, kParamCount };
  static ParamSchema param_schema() noexcept;
  static std::span<const std::string_view> names() noexcept { return {}; }

  explicit OpenLoop(std::span<const double> params) : Controller(params) {}
  std::string_view type() const noexcept override { return "open_loop"; }
  ParamSchema schema() const noexcept override { return param_schema(); }
  std::span<const std::string_view> internal_names() const noexcept override { return names(); }
  void reset(double, double) override {}
  double step(const Measurement&, const Setpoint& r) noexcept override { return r.xd * p(kK) / p(kA); }
  std::span<const double> internals() const noexcept override { return {}; }
};

}  // namespace pealab

#include <array>

#include "control/controller.hpp"
#include "control/asmc.hpp"
#include "control/olnn_smc.hpp"
#include "control/open_loop.hpp"
#include "control/pid_dob.hpp"

namespace pealab {

namespace {
template <class C>
std::unique_ptr<Controller> make(std::span<const double> params) {
  return std::make_unique<C>(params);
}

// New controllers register here: type, label, description, schema, internals, factory.
const std::array<ControllerInfo, 4> kRegistry{{
    {"open_loop", "Open loop", "u = xd k/a: static inverse of the identified DC gain (no feedback)",
     OpenLoop::param_schema(), OpenLoop::names(), &make<OpenLoop>},
    {"pid_dob", "PID+DOB", "PID (eq. 46) with a disturbance observer on the identified model (eq. 45, Section 5.1.1)",
     PidDob::param_schema(), PidDob::names(), &make<PidDob>},
    {"asmc", "ASMC", "adaptive sliding mode control with a nominal-model servo (eq. 47, Section 5.1.2)",
     Asmc::param_schema(), Asmc::names(), &make<Asmc>},
    {"olnn_smc", "OLNN-SMC", "online neural network (eqs. 8-17) + adaptive sliding mode (eqs. 28, 43, 44)",
     OlnnSmc::param_schema(), OlnnSmc::names(), &make<OlnnSmc>},
}};
}  // namespace

std::span<const ControllerInfo> controller_registry() noexcept { return kRegistry; }

const ControllerInfo* find_controller(std::string_view type) noexcept {
  for (const auto& info : kRegistry)
    if (info.type == type) return &info;
  return nullptr;
}

std::vector<double> default_params(const ControllerInfo& info) {
  std::vector<double> v;
  v.reserve(info.schema.size());
  for (const auto& s : info.schema) v.push_back(s.default_value);
  return v;
}

}  // namespace pealab

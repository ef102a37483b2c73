#include <array>

#include "control/controller.hpp"
#include "control/open_loop.hpp"

namespace pealab {

namespace {
template <class C>
std::unique_ptr<Controller> make(std::span<const double> params) {
  return std::make_unique<C>(params);
}

// New controllers register here: type, label, description, schema, internals, factory.
const std::array<ControllerInfo, 1> kRegistry{{
    {"open_loop", "Open loop", "u = xd k/a: static inverse of the identified DC gain (no feedback)",
     OpenLoop::param_schema(), OpenLoop::names(), &make<OpenLoop>},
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

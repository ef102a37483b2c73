#include "control/open_loop.hpp"

namespace pealab {

namespace {
constexpr std::array<ParamSpec, OpenLoop::kParamCount> kSchema{{
    {"k", "1/s^2", 30515.0, 1.0, 1e9, "nominal stiffness of the identified model"},
    {"a", "um/(V s^2)", 32064.0, 1.0, 1e9, "nominal electromechanical ratio; u = xd*k/a"},
}};
}  // namespace

ParamSchema OpenLoop::param_schema() noexcept { return kSchema; }

namespace {
const ControllerRegistrar kRegistrar{{
    {"open_loop", "Open loop", "u = xd k/a: static inverse of the identified DC gain (no feedback)",
     kSchema, {}, {}, {}, nullptr, 0},
    &make_controller_of<OpenLoop>, "", ""}};  // built in: no plugin file
}  // namespace

}  // namespace pealab

#include "common/param_schema.hpp"

#include <sstream>

namespace pealab {

std::string describe_range(const ParamSpec& spec) {
  std::ostringstream os;
  os.precision(10);
  os << "[" << spec.min << ", " << spec.max << "]";
  if (!spec.unit.empty() && spec.unit != "-") os << " " << spec.unit;
  return os.str();
}

}  // namespace pealab

#include "common/param_schema.hpp"

#include <sstream>

namespace pealab {

std::string describe_range(const ParamSpec& spec) {
  std::ostringstream os;
  os.precision(10);
  os << (spec.integer ? "an integer in [" : "[") << spec.min << ", " << spec.max << ']';
  if (!spec.unit.empty() && spec.unit != "-") os << ' ' << spec.unit;
  return os.str();
}

std::optional<ParamError> check_ranges(ParamSchema schema, std::span<const double> values) {
  if (values.size() != schema.size())
    return ParamError{"", "expected " + std::to_string(schema.size()) + " parameter values, got " +
                              std::to_string(values.size())};
  for (std::size_t i = 0; i < schema.size(); ++i) {
    if (param_in_range(schema[i], values[i])) continue;
    std::ostringstream os;
    os.precision(10);
    os << values[i] << " is out of range; allowed " << describe_range(schema[i]);
    return ParamError{std::string(schema[i].name), os.str()};
  }
  return std::nullopt;
}

}  // namespace pealab

#pragma once
// One schema entry per tunable parameter (controllers, plant): the UI form, validation errors
// and docs all come from these tables, defined next to the class that uses them.
#include <cmath>
#include <cstddef>
#include <optional>
#include <span>
#include <string_view>

namespace pealab {

/// Name, unit, default, allowed closed range and help text of one parameter.
struct ParamSpec {
  std::string_view name;
  std::string_view unit;
  double default_value;
  double min;
  double max;
  std::string_view help;
};

using ParamSchema = std::span<const ParamSpec>;

/// Index of `name` in `schema`, or nullopt.
inline std::optional<std::size_t> find_param(ParamSchema schema, std::string_view name) {
  for (std::size_t i = 0; i < schema.size(); ++i)
    if (schema[i].name == name) return i;
  return std::nullopt;
}

/// True if `value` is finite and inside the entry's [min, max].
inline bool param_in_range(const ParamSpec& spec, double value) noexcept {
  return std::isfinite(value) && value >= spec.min && value <= spec.max;
}

}  // namespace pealab

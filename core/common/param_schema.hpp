#pragma once
// One schema entry per tunable parameter (controllers, plant): the UI form, validation errors
// and docs all come from these tables, defined next to the class that uses them.
#include <cmath>
#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace pealab {

/// Name, unit, default, allowed closed range, help text and kind (integer or real) of one parameter.
struct ParamSpec {
  std::string_view name;
  std::string_view unit;
  double default_value;
  double min;
  double max;
  std::string_view help;
  bool integer = false;  ///< only whole numbers are allowed (e.g. an operator count)
};

using ParamSchema = std::span<const ParamSpec>;

/// A rejected parameter set: the parameter at fault (schema name) and why.
struct ParamError {
  std::string field;
  std::string message;
};

/// Index of `name` in `schema`, or nullopt.
inline std::optional<std::size_t> find_param(ParamSchema schema, std::string_view name) {
  for (std::size_t i = 0; i < schema.size(); ++i)
    if (schema[i].name == name) return i;
  return std::nullopt;
}

/// True if `value` is finite, inside the entry's [min, max] and whole when the entry is an integer.
inline bool param_in_range(const ParamSpec& spec, double value) noexcept {
  return std::isfinite(value) && value >= spec.min && value <= spec.max &&
         (!spec.integer || value == std::floor(value));
}

/// "[lo, hi] unit" (the allowed range as every error message spells it).
std::string describe_range(const ParamSpec& spec);

/// Per-parameter check of a full value vector (schema order): size, finiteness, range, integers.
std::optional<ParamError> check_ranges(ParamSchema schema, std::span<const double> values);

}  // namespace pealab

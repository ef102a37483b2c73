#pragma once
#include <ostream>
#include <span>
#include <string>
#include <vector>

namespace pealab::json {

/// Writes columns as CSV: a header row of names, then one row per sample, each number in its
/// shortest round-trip form (so a CSV read back gives the same doubles).
void write_csv(std::ostream& os, const std::vector<std::string>& names,
               const std::vector<std::span<const double>>& columns);

/// Shortest round-trip text of a double ("nan"/"inf" spelled out).
std::string format_double(double v);

}  // namespace pealab::json

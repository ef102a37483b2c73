#pragma once
// The pure part of a study (a base experiment swept over axes): the values of one grid axis
// (list, linspace, logspace), the points of a grid (the product of its axes, last axis fastest)
// and the draws of a Monte-Carlo sample. No JSON here: the edge (server/json/study_json) maps
// config paths to these numbers. Every draw depends only on (seed, sample, axis), never on the
// order or the machine the samples run on, so a study split into shards draws the same values.
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

namespace pealab::study {

/// n values evenly spaced from a to b inclusive (n = 1 gives {a}).
std::vector<double> linspace(double a, double b, std::size_t n);
/// n values 10^e for e evenly spaced in [a, b] (exponents, as numpy.logspace).
std::vector<double> logspace(double a, double b, std::size_t n);

/// Number of grid points: the product of the axis sizes (0 if any axis is empty; saturates at
/// SIZE_MAX instead of overflowing).
std::size_t grid_size(std::span<const std::size_t> axis_sizes) noexcept;
/// The axis indices of grid point `k` (mixed radix, the last axis varies fastest).
std::vector<std::size_t> grid_index(std::size_t k, std::span<const std::size_t> axis_sizes);

/// A Monte-Carlo distribution of one varied value.
struct Distribution {
  enum class Kind { kRelative, kUniform, kNormal };
  Kind kind = Kind::kUniform;
  double a = 0.0;  ///< relative: r; uniform: lo; normal: mean
  double b = 0.0;  ///< uniform: hi; normal: std
};

/// Uniform in [0, 1) from (seed, sample, axis): splitmix64 over the three, so each draw is a
/// pure function of its coordinates.
double unit_uniform(std::uint64_t seed, std::uint64_t sample, std::uint64_t axis, std::uint64_t stream = 0) noexcept;

/// The value of axis `axis` for sample `sample`: relative r draws base * (1 + r u), u uniform
/// in [-1, 1); uniform draws lo + (hi - lo) u; normal draws mean + std z (Box-Muller on two
/// independent uniforms of the same coordinates).
double draw(const Distribution& d, double base, std::uint64_t seed, std::uint64_t sample, std::uint64_t axis) noexcept;

/// Contiguous point ranges [begin, end) of `shards` shards over n points (sizes differ by at
/// most one; shard k gets the k-th range).
std::vector<std::pair<std::size_t, std::size_t>> shard_ranges(std::size_t n, std::size_t shards);

}  // namespace pealab::study

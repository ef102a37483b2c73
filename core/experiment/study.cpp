#include "experiment/study.hpp"

#include <cmath>
#include <limits>
#include <numbers>
#include <stdexcept>

namespace pealab::study {

std::vector<double> linspace(double a, double b, std::size_t n) {
  std::vector<double> v(n);
  if (n == 1) v[0] = a;
  // a + (b - a) k / (n - 1), with the end point exact (no accumulated rounding).
  for (std::size_t k = 0; n > 1 && k < n; ++k)
    v[k] = k + 1 == n ? b : a + (b - a) * static_cast<double>(k) / static_cast<double>(n - 1);
  return v;
}

std::vector<double> logspace(double a, double b, std::size_t n) {
  auto v = linspace(a, b, n);
  for (double& x : v) x = std::pow(10.0, x);
  return v;
}

std::size_t grid_size(std::span<const std::size_t> axis_sizes) noexcept {
  std::size_t n = 1;
  for (std::size_t s : axis_sizes) {
    if (s == 0) return 0;
    if (n > std::numeric_limits<std::size_t>::max() / s) return std::numeric_limits<std::size_t>::max();
    n *= s;
  }
  return n;
}

std::vector<std::size_t> grid_index(std::size_t k, std::span<const std::size_t> axis_sizes) {
  std::vector<std::size_t> idx(axis_sizes.size());
  for (std::size_t i = axis_sizes.size(); i-- > 0;) {
    idx[i] = k % axis_sizes[i];
    k /= axis_sizes[i];
  }
  return idx;
}

namespace {
std::uint64_t splitmix64(std::uint64_t x) noexcept {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}
}  // namespace

double unit_uniform(std::uint64_t seed, std::uint64_t sample, std::uint64_t axis, std::uint64_t stream) noexcept {
  std::uint64_t h = splitmix64(seed);
  h = splitmix64(h ^ sample);
  h = splitmix64(h ^ (axis * 2 + stream));
  return static_cast<double>(h >> 11) * 0x1.0p-53;  // 53 random bits: [0, 1)
}

double draw(const Distribution& d, double base, std::uint64_t seed, std::uint64_t sample, std::uint64_t axis) noexcept {
  const double u = unit_uniform(seed, sample, axis, 0);
  switch (d.kind) {
    case Distribution::Kind::kRelative: return base * (1.0 + d.a * (2.0 * u - 1.0));
    case Distribution::Kind::kUniform: return d.a + (d.b - d.a) * u;
    case Distribution::Kind::kNormal: {
      const double u2 = unit_uniform(seed, sample, axis, 1);
      const double z = std::sqrt(-2.0 * std::log(1.0 - u)) * std::cos(2.0 * std::numbers::pi * u2);
      return d.a + d.b * z;
    }
  }
  return base;
}

std::vector<std::pair<std::size_t, std::size_t>> shard_ranges(std::size_t n, std::size_t shards) {
  if (shards == 0) throw std::invalid_argument("shard_ranges: shards must be positive");
  std::vector<std::pair<std::size_t, std::size_t>> r;
  const std::size_t q = n / shards, rem = n % shards;
  std::size_t begin = 0;
  for (std::size_t k = 0; k < shards; ++k) {
    const std::size_t len = q + (k < rem ? 1 : 0);
    r.emplace_back(begin, begin + len);
    begin += len;
  }
  return r;
}

}  // namespace pealab::study

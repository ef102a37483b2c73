#include "db/trace_codec.hpp"

#include <xxhash.h>
#include <zstd.h>

#include <algorithm>
#include <bit>
#include <cstring>

namespace pealab::db::trace_codec {

namespace {

constexpr std::size_t kEntryBytes = 12;  // u32 size + u64 xxh64

void put_u32(std::byte* p, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) p[i] = std::byte((v >> (8 * i)) & 0xff);
}
void put_u64(std::byte* p, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) p[i] = std::byte((v >> (8 * i)) & 0xff);
}
std::uint32_t get_u32(const std::byte* p) {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= std::uint32_t(std::to_integer<unsigned>(p[i])) << (8 * i);
  return v;
}
std::uint64_t get_u64(const std::byte* p) {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= std::uint64_t(std::to_integer<unsigned>(p[i])) << (8 * i);
  return v;
}

// Order-preserving map of IEEE-754 bits to unsigned integers (and back): negative values have
// every bit flipped, positive ones the sign bit set, so integer order = numeric order and
// consecutive floats are consecutive integers (also across zero, up to the two zeros).
std::uint64_t to_ordered(double v) {
  const auto u = std::bit_cast<std::uint64_t>(v);
  return (u >> 63) ? ~u : (u | (std::uint64_t(1) << 63));
}
double from_ordered(std::uint64_t o) {
  const std::uint64_t u = (o >> 63) ? (o & ~(std::uint64_t(1) << 63)) : ~o;
  return std::bit_cast<double>(u);
}
std::uint64_t zigzag(std::uint64_t d) { return (d << 1) ^ (std::uint64_t(0) - (d >> 63)); }
std::uint64_t unzigzag(std::uint64_t z) { return (z >> 1) ^ (std::uint64_t(0) - (z & 1)); }

// The prediction of o[i] by the polynomial through the k previous values leaves the k-th
// backward difference: o[i] - sum_{j=1..k} (-1)^(j+1) C(k, j) o[i-j] = Δ^k o[i] (wrapping uint64).

// The polynomial order (1..4) that leaves the fewest significant residual bits in a block:
// very smooth channels (references, slow states) gain ~10 bits a sample per order, noisy ones
// lose a bit per order.
int best_order(std::span<const double> v) {
  // o - prediction_k = the k-th backward difference of o: a chain of differences per sample.
  std::uint64_t bits[5] = {};
  std::uint64_t last[4] = {};  // last[k-1] = previous sample's (k-1)-th difference (last[0] = o)
  for (std::size_t i = 0; i < v.size(); ++i) {
    std::uint64_t d = to_ordered(v[i]);
    for (int k = 1; k <= 4; ++k) {
      const std::uint64_t next = d - last[k - 1];
      last[k - 1] = d;
      d = next;
      bits[k] += 64 - static_cast<unsigned>(std::countl_zero(zigzag(d)));
    }
  }
  int best = 1;
  for (int k = 2; k <= 4; ++k)
    if (bits[k] < bits[best]) best = k;
  return best;
}

// Residuals of one block (wrapping integer arithmetic: exact both ways). `order` is used by kAuto.
void forward(std::span<const double> v, Transform tr, int order, std::vector<std::uint64_t>& r) {
  r.resize(v.size());
  std::uint64_t p1 = 0, p2 = 0;  // previous two ordered values (0 before the block)
  std::uint64_t prev[4] = {};
  for (std::size_t i = 0; i < v.size(); ++i) {
    const std::uint64_t o = to_ordered(v[i]);
    switch (tr) {
      case Transform::kNone: r[i] = std::bit_cast<std::uint64_t>(v[i]); break;
      case Transform::kXorPrev: r[i] = o ^ p1; break;
      case Transform::kDelta1: r[i] = zigzag(o - p1); break;
      case Transform::kDelta2: r[i] = zigzag(o - (2 * p1 - p2)); break;  // o - p1 - (p1 - p2)
      case Transform::kAuto: {  // the order-th difference (o minus its order-k polynomial prediction)
        std::uint64_t d = o;
        for (int k = 0; k < order; ++k) {
          const std::uint64_t next = d - prev[k];
          prev[k] = d;
          d = next;
        }
        r[i] = zigzag(d);
        break;
      }
    }
    p2 = p1;
    p1 = o;
  }
}

// kAuto's inverse for one order, the order a compile-time constant (the hot loop of a read).
template <int K>
void inverse_poly(std::span<const std::uint64_t> r, double* out) {
  std::uint64_t prev[4] = {};
  for (std::size_t i = 0; i < r.size(); ++i) {
    std::uint64_t p;
    if constexpr (K == 1) p = prev[0];
    else if constexpr (K == 2) p = 2 * prev[0] - prev[1];
    else if constexpr (K == 3) p = 3 * prev[0] - 3 * prev[1] + prev[2];
    else p = 4 * prev[0] - 6 * prev[1] + 4 * prev[2] - prev[3];
    const std::uint64_t o = unzigzag(r[i]) + p;
    out[i] = from_ordered(o);
    if constexpr (K >= 4) prev[3] = prev[2];
    if constexpr (K >= 3) prev[2] = prev[1];
    if constexpr (K >= 2) prev[1] = prev[0];
    prev[0] = o;
  }
}

void inverse(std::span<const std::uint64_t> r, Transform tr, int order, double* out) {
  if (tr == Transform::kAuto) {
    switch (order) {
      case 1: return inverse_poly<1>(r, out);
      case 2: return inverse_poly<2>(r, out);
      case 3: return inverse_poly<3>(r, out);
      default: return inverse_poly<4>(r, out);
    }
  }
  std::uint64_t p1 = 0, p2 = 0;
  for (std::size_t i = 0; i < r.size(); ++i) {
    std::uint64_t o = 0;
    switch (tr) {
      case Transform::kNone: out[i] = std::bit_cast<double>(r[i]); continue;
      case Transform::kXorPrev: o = r[i] ^ p1; break;
      case Transform::kDelta1: o = unzigzag(r[i]) + p1; break;
      case Transform::kDelta2: o = unzigzag(r[i]) + (2 * p1 - p2); break;
      case Transform::kAuto: break;  // above
    }
    out[i] = from_ordered(o);
    p2 = p1;
    p1 = o;
  }
}

// Byte plane b of residual i goes to b * n + i (little-endian byte order on every host).
void shuffle(std::span<const std::uint64_t> r, std::vector<std::byte>& out) {
  const std::size_t n = r.size();
  out.resize(n * 8);
  auto* p = reinterpret_cast<unsigned char*>(out.data());
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t x = r[i];
    for (std::size_t b = 0; b < 8; ++b) p[b * n + i] = static_cast<unsigned char>(x >> (8 * b));
  }
}

void unshuffle(std::span<const std::byte> in, std::vector<std::uint64_t>& r) {
  const std::size_t n = in.size() / 8;
  r.resize(n);
  const auto* p = reinterpret_cast<const unsigned char*>(in.data());
  // One pass over the eight planes at once (eight sequential streams).
  for (std::size_t i = 0; i < n; ++i)
    r[i] = std::uint64_t(p[i]) | std::uint64_t(p[n + i]) << 8 | std::uint64_t(p[2 * n + i]) << 16 |
           std::uint64_t(p[3 * n + i]) << 24 | std::uint64_t(p[4 * n + i]) << 32 | std::uint64_t(p[5 * n + i]) << 40 |
           std::uint64_t(p[6 * n + i]) << 48 | std::uint64_t(p[7 * n + i]) << 56;
}

}  // namespace

std::uint64_t xxh64(std::span<const std::byte> bytes) { return XXH64(bytes.data(), bytes.size(), 0); }

Encoded encode(std::span<const double> samples, Transform transform, int level) {
  const std::size_t n = samples.size();
  const std::size_t blocks = (n + kBlockSamples - 1) / kBlockSamples;
  const std::size_t header = 4 + kEntryBytes * blocks;
  Encoded e;
  e.blob.resize(header);
  put_u32(e.blob.data(), static_cast<std::uint32_t>(blocks));
  std::vector<std::uint64_t> residuals;
  std::vector<std::byte> shuffled;
  ZSTD_CCtx* cctx = ZSTD_createCCtx();
  if (!cctx) throw std::bad_alloc();
  try {
    for (std::size_t k = 0; k < blocks; ++k) {
      const std::size_t b = k * kBlockSamples, m = std::min(kBlockSamples, n - b);
      const auto block = samples.subspan(b, m);
      const int order = transform == Transform::kAuto ? best_order(block) : 0;
      forward(block, transform, order, residuals);
      shuffle(residuals, shuffled);
      const std::size_t at = e.blob.size();
      // kAuto: the block starts with its order (1 byte), then the zstd frame.
      const std::size_t head = transform == Transform::kAuto ? 1 : 0;
      e.blob.resize(at + head + ZSTD_compressBound(shuffled.size()));
      if (head) e.blob[at] = std::byte(order);
      const std::size_t packed = ZSTD_compressCCtx(cctx, e.blob.data() + at + head, e.blob.size() - at - head,
                                                   shuffled.data(), shuffled.size(), level);
      if (ZSTD_isError(packed)) throw std::runtime_error(std::string("zstd: ") + ZSTD_getErrorName(packed));
      const std::size_t size = head + packed;
      e.blob.resize(at + size);
      std::byte* entry = e.blob.data() + 4 + kEntryBytes * k;
      put_u32(entry, static_cast<std::uint32_t>(size));
      put_u64(entry + 4, xxh64({e.blob.data() + at, size}));
    }
  } catch (...) {
    ZSTD_freeCCtx(cctx);
    throw;
  }
  ZSTD_freeCCtx(cctx);
  e.checksum = xxh64({e.blob.data(), header});
  return e;
}

void decode(const ReadBytes& read, std::size_t blob_size, std::uint64_t checksum, std::size_t samples,
            std::size_t begin, std::size_t end, std::vector<double>& out, Transform transform) {
  end = std::min(end, samples);
  begin = std::min(begin, end);
  out.resize(end - begin);
  const std::size_t blocks = (samples + kBlockSamples - 1) / kBlockSamples;
  const std::size_t header_size = 4 + kEntryBytes * blocks;
  if (blob_size < header_size) throw Corrupt("the blob is shorter than its block table");
  std::vector<std::byte> header(header_size);
  read(0, header);
  if (xxh64(header) != checksum) throw Corrupt("the block table does not match its checksum");
  if (get_u32(header.data()) != blocks) throw Corrupt("the block count does not match the sample count");
  if (begin == end) return;
  // Offsets of every block (the table is small: 12 bytes per 64 Ki samples).
  std::vector<std::size_t> offset(blocks + 1);
  offset[0] = header_size;
  for (std::size_t k = 0; k < blocks; ++k) offset[k + 1] = offset[k] + get_u32(header.data() + 4 + kEntryBytes * k);
  if (offset[blocks] != blob_size) throw Corrupt("the block sizes do not add up to the blob size");

  std::vector<std::byte> packed, shuffled;
  std::vector<std::uint64_t> residuals;
  std::vector<double> values;
  ZSTD_DCtx* dctx = ZSTD_createDCtx();
  if (!dctx) throw std::bad_alloc();
  try {
    for (std::size_t k = begin / kBlockSamples; k * kBlockSamples < end; ++k) {
      const std::size_t b = k * kBlockSamples, m = std::min(kBlockSamples, samples - b);
      packed.resize(offset[k + 1] - offset[k]);
      read(offset[k], packed);
      if (xxh64(packed) != get_u64(header.data() + 4 + kEntryBytes * k + 4))
        throw Corrupt("block " + std::to_string(k) + " does not match its checksum");
      shuffled.resize(m * 8);
      int order = 0;
      std::size_t head = 0;
      if (transform == Transform::kAuto) {
        if (packed.empty()) throw Corrupt("block " + std::to_string(k) + " is empty");
        order = std::to_integer<int>(packed[0]);
        head = 1;
        if (order < 1 || order > 4) throw Corrupt("block " + std::to_string(k) + " has an unknown prediction order");
      }
      const std::size_t got =
          ZSTD_decompressDCtx(dctx, shuffled.data(), shuffled.size(), packed.data() + head, packed.size() - head);
      if (ZSTD_isError(got) || got != shuffled.size())
        throw Corrupt("block " + std::to_string(k) + " does not decompress to its " + std::to_string(m) + " samples");
      unshuffle(shuffled, residuals);
      // The whole block decodes (the prediction runs from its start); copy the window's part.
      const std::size_t lo = std::max(begin, b), hi = std::min(end, b + m);
      if (lo == b && hi == b + m) {
        inverse(residuals, transform, order, out.data() + (b - begin));
      } else {
        values.resize(m);
        inverse(residuals, transform, order, values.data());
        std::copy(values.begin() + static_cast<std::ptrdiff_t>(lo - b), values.begin() + static_cast<std::ptrdiff_t>(hi - b),
                  out.begin() + static_cast<std::ptrdiff_t>(lo - begin));
      }
    }
  } catch (...) {
    ZSTD_freeDCtx(dctx);
    throw;
  }
  ZSTD_freeDCtx(dctx);
}

}  // namespace pealab::db::trace_codec

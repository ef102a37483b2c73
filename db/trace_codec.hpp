#pragma once
// Lossless, chunked compression of one trace channel (float64 samples) for the `traces` table.
//
// A channel is cut into blocks of kBlockSamples samples; each block is encoded on its own, so a
// narrow window decompresses only the blocks it touches. Per block (`kAuto`, the stored scheme):
//   1. transform: the IEEE-754 bits of each sample as an order-preserving uint64 (negative
//      values flipped), minus its prediction by the polynomial through the k previous values
//      (the k-th difference, k = 1..4 chosen per block as the one leaving the fewest significant
//      bits), zigzag-mapped. Smooth signals, sample times k*dt and ADC/DAC codes lo + code*q all
//      have small residuals, so the high bytes are zero;
//   2. byte shuffle: byte plane 0 of every residual, then plane 1, ... (zstd sees long runs);
//   3. zstd (level kZstdLevel), after one byte holding k.
// The integer arithmetic is exact and wraps, so decoding is bit exact on every host (no
// floating-point prediction whose rounding could depend on the compiler or FMA).
//
// Blob layout (little-endian):  u32 block_count, then per block {u32 size, u64 xxh64(bytes)},
// then the compressed blocks in order. The `traces.checksum` column holds XXH64 of that header,
// and the header holds XXH64 of each block: a window verifies the header and the blocks it reads
// (a Merkle chain), a full read verifies everything.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <stdexcept>
#include <span>
#include <string>
#include <string_view>
#include <vector>

namespace pealab::db::trace_codec {

/// Samples per independently compressed block (64 Ki samples = 512 KiB raw).
inline constexpr std::size_t kBlockSamples = 65536;
inline constexpr int kZstdLevel = 1;

/// Transforms before the byte shuffle and zstd (the stored scheme uses kAuto; the others are
/// kept for the benchmark that chose it).
enum class Transform { kNone, kXorPrev, kDelta1, kDelta2, kAuto };

/// `traces.encoding` of the blobs `encode` writes; 'f64le' (raw little-endian doubles) is the
/// legacy encoding, still read.
inline constexpr std::string_view kEncoding = "zstd-poly-shuffle-64k";
inline constexpr std::string_view kLegacyEncoding = "f64le";

/// An encoded channel: the blob and the checksum of its header (for `traces.checksum`).
struct Encoded {
  std::vector<std::byte> blob;
  std::uint64_t checksum = 0;
};

/// Encodes `samples` (the transform is a parameter for the benchmark only).
Encoded encode(std::span<const double> samples, Transform transform = Transform::kAuto,
               int level = kZstdLevel);

/// The bytes [offset, offset + n) of a stored blob; throws on failure.
using ReadBytes = std::function<void(std::size_t offset, std::span<std::byte> out)>;

/// Thrown when a blob does not match its checksums or does not decode.
class Corrupt : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Decodes samples [begin, end) of a channel of `samples` samples whose blob (of `blob_size`
/// bytes) is read through `read`, verifying the header against `checksum` and every block read
/// against its header entry. Reads only the header and the blocks the window touches.
void decode(const ReadBytes& read, std::size_t blob_size, std::uint64_t checksum, std::size_t samples,
            std::size_t begin, std::size_t end, std::vector<double>& out, Transform transform = Transform::kAuto);

/// XXH64 (seed 0) of bytes.
std::uint64_t xxh64(std::span<const std::byte> bytes);

}  // namespace pealab::db::trace_codec

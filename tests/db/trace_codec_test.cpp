// The trace codec (db/trace_codec.hpp): every block form round-trips bit for bit, windows decode
// only what they need, hints that do not hold fall back to the generic form, damage is refused,
// and blobs of the earlier 64 Ki-sample encoding still decode.
#include "db/trace_codec.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

namespace {
namespace codec = pealab::db::trace_codec;

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() && (a.empty() || std::memcmp(a.data(), b.data(), a.size() * 8) == 0);
}

// Decodes [b, e) of an encoded channel of n samples, counting the bytes read.
std::vector<double> decode(const codec::Encoded& enc, std::size_t n, std::size_t b, std::size_t e,
                           std::size_t* read_bytes = nullptr, std::string_view encoding = codec::kEncoding) {
  std::vector<double> out;
  std::size_t got = 0;
  const codec::ReadBytes read = [&](std::size_t off, std::span<std::byte> dst) {
    ASSERT_LE(off + dst.size(), enc.blob.size());
    std::memcpy(dst.data(), enc.blob.data() + off, dst.size());
    got += dst.size();
  };
  codec::decode(encoding, read, enc.blob.size(), enc.checksum, n, b, e, out);
  if (read_bytes) *read_bytes = got;
  return out;
}

void expect_round_trip(const std::vector<double>& v, const codec::EncodeOptions& o = {}) {
  const auto enc = codec::encode(v, o);
  EXPECT_TRUE(same_bits(decode(enc, v.size(), 0, v.size()), v));
  const std::size_t B = codec::kBlockSamples;
  for (auto [b, e] : {std::pair<std::size_t, std::size_t>{0, 1}, {10, 20}, {B - 5, B + 5}, {B, 2 * B},
                      {v.size() - 3, v.size()}, {v.size() / 2, v.size() / 2}}) {
    if (e > v.size() || b > e) continue;
    EXPECT_TRUE(same_bits(decode(enc, v.size(), b, e), std::vector<double>(v.begin() + b, v.begin() + e)))
        << "window " << b << ".." << e;
  }
}

constexpr std::size_t kN = 3 * codec::kBlockSamples + 1234;  // four blocks, the last one short

TEST(TraceCodec, EveryFormRoundTripsBitForBit) {
  const double dt = 2e-4, q = 20.0 / 65535.0;
  std::vector<double> t, adc, zero, poly, odd;
  std::mt19937_64 rng(3);
  for (std::size_t i = 0; i < kN; ++i) {
    const auto k = static_cast<std::int64_t>(i) - 5000;  // the settle phase: negative times
    t.push_back(static_cast<double>(k) * dt);
    adc.push_back(0.0 + std::floor((5.0 - 2.0 * std::cos(1e-3 * static_cast<double>(i))) / q + 0.5) * q);
    zero.push_back(i < 2 * codec::kBlockSamples ? 0.0 : -2.5);  // held, stepping at a block boundary
    poly.push_back(std::bit_cast<double>(rng()));  // any bit pattern: NaNs, infinities, subnormals
  }
  for (double v : {0.0, -0.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity(),
                   std::numeric_limits<double>::denorm_min(), -std::numeric_limits<double>::max()})
    odd.insert(odd.end(), 1000, v);
  expect_round_trip(t, {.ramp_step = dt});
  expect_round_trip(adc, {.grid = codec::Grid{0.0, q}});
  expect_round_trip(zero);
  expect_round_trip(poly);
  expect_round_trip(odd, {.grid = codec::Grid{0.0, q}, .ramp_step = dt});

  const auto f = codec::forms(codec::encode(t, {.ramp_step = dt}).blob);
  EXPECT_EQ(f.ramp, 4u);
  EXPECT_EQ(codec::forms(codec::encode(adc, {.grid = codec::Grid{0.0, q}}).blob).grid, 4u);
  EXPECT_EQ(codec::forms(codec::encode(zero).blob).constant, 4u);
  EXPECT_EQ(codec::forms(codec::encode(poly).blob).poly, 4u);
  // The forms are what makes a channel small: t and a held value cost ~a header per block, an
  // ADC channel under a bit a sample.
  EXPECT_LT(codec::encode(t, {.ramp_step = dt}).blob.size(), 4 * 64u);
  EXPECT_LT(codec::encode(zero).blob.size(), 4 * 64u);
  EXPECT_LT(codec::encode(adc, {.grid = codec::Grid{0.0, q}}).blob.size() * 40, kN * 8);
  EXPECT_GT(codec::encode(poly).blob.size(), kN * 8 * 95 / 100);  // noise does not compress
}

TEST(TraceCodec, HintsThatDoNotHoldFallBackPerBlock) {
  const double q = 10.0 / 65535.0;
  std::vector<double> u;
  for (std::size_t i = 0; i < kN; ++i) u.push_back(std::floor(2e-3 * static_cast<double>(i)) * q);
  u[codec::kBlockSamples + 7] += 1e-12;  // one sample off the grid: its block only is not codes
  const auto enc = codec::encode(u, {.grid = codec::Grid{0.0, q}});
  const auto f = codec::forms(enc.blob);
  EXPECT_EQ(f.grid, 3u);
  EXPECT_EQ(f.poly, 1u);
  expect_round_trip(u, {.grid = codec::Grid{0.0, q}});
  // A wrong grid or a wrong sample period is only a missed saving.
  expect_round_trip(u, {.grid = codec::Grid{0.1, q}});
  std::vector<double> t;
  for (std::size_t i = 0; i < kN; ++i) t.push_back(static_cast<double>(i) * 1e-4);
  expect_round_trip(t, {.ramp_step = 2e-4});
  EXPECT_EQ(codec::forms(codec::encode(t, {.ramp_step = 2e-4}).blob).ramp, 0u);
}

TEST(TraceCodec, AWindowReadsOnlyTheBlocksItTouches) {
  std::vector<double> v;
  for (std::size_t i = 0; i < 20 * codec::kBlockSamples; ++i) v.push_back(std::sin(1e-3 * static_cast<double>(i)) + 1e-7 * std::sin(0.7 * static_cast<double>(i)));
  const auto enc = codec::encode(v);
  std::size_t all = 0, window = 0;
  decode(enc, v.size(), 0, v.size(), &all);
  const std::size_t b = 7 * codec::kBlockSamples + 100;
  const auto w = decode(enc, v.size(), b, b + 1000, &window);
  EXPECT_TRUE(same_bits(w, std::vector<double>(v.begin() + b, v.begin() + b + 1000)));
  EXPECT_LT(window * 10, all);  // the table and one block of twenty
}

TEST(TraceCodec, DamageIsRefused) {
  std::vector<double> v;
  for (std::size_t i = 0; i < kN; ++i) v.push_back(std::cos(1e-3 * static_cast<double>(i)));
  auto enc = codec::encode(v);
  auto bad = enc;
  bad.blob.back() ^= std::byte{1};
  EXPECT_THROW(decode(bad, kN, 0, kN), codec::Corrupt);
  EXPECT_NO_THROW(decode(bad, kN, 0, 10));  // the damaged last block is not read
  bad = enc;
  bad.blob[5] ^= std::byte{1};  // the block table
  EXPECT_THROW(decode(bad, kN, 0, 1), codec::Corrupt);
  EXPECT_THROW(decode(enc, kN + codec::kBlockSamples, 0, 1), codec::Corrupt);  // wrong sample count
}

// A blob of the earlier encoding (64 Ki-sample blocks, k-th difference + eight byte planes +
// zstd), written by the code that stored it: 200 samples of a cosine with a NaN, -0 and inf.
TEST(TraceCodec, TheEarlier64kEncodingStillDecodes) {
  const std::string hex =
    "01000000020400002629672c374d272c0428b52ffd604005bd1f00843bff57a0b8b95ff591a57f81a1fb3d77cbbfeed187fb"
    "1b3dce5fa3db3d09d32573e9f9f0e84c2a9e18bae824c082ba2618f010605af0d68a28044e50be54741ea85846b62804f04e"
    "56e0dc9e56e87028c2647266a0a42c26347ad236d8fe5cba5a7809111b1955fbc33d832da0afebfb6f19379573b16bd17133"
    "c76bc939bf35c3d1415d5301a717e731f18793ebffb3db65ad7769fe10cf65e3a9b31b476371cb22e0660684d0a4327ab864"
    "be7658027ad84e5612d47adabadc98884800d6c278e4a0aa8e30124210ff923107020f10ac13a5eae9a3ea7a304d2d98bf9e"
    "72ce679f60a281f0c27c46aa96df98dfc08a64f7385b4713f41e1f28ddbec1b56399ef6ae3b388c63c68e8db9d113ca616dc"
    "199e9f89137171b9bcdd83d8785f24026e700d79d671e52110ac469e988e76f89e938d2ccddff4e72b8676feae8a7a97a37b"
    "8edf424c7be17a4e61499aeaa34e47b25ba564e417f6626bad1af830c4b477b61dec83bb5d9f6188ff15ce2bf63875326b7b"
    "96dd869a5184aedbfcbec9ea819742323900090f33cc380730e3d99ecdff28fa4e4a6230e5c26ccb4273677422c449328e26"
    "7cad41d139aecdd74f7d1ededff762481b3bde29cd86ae766191765c0a51273a98056eaa02392ad5563d72bfb257a206bcbc"
    "51d48347ea486e218910922c5f441bd3006c856736a76a3ac6c60f95a9dd5a8d7ce017cea2d566c9abd878e41c997a124c94"
    "ed3a53ed579f7da2da5d7c84a9eeb4b07bff8665eb22a76bee701a6a2aa47a50f8b26431bed0ad25629247fed1c5e8faf226"
    "3422403ad98b6c44085a8869e8ea664379fcb40ab1cf4258ab36e22f73ff1b720509f4d7af8b4318ca7f2bcc7dee546c4cee"
    "cd2edb0baa5f10bc7e06d972223089c5476ad21e6cbfee707fe01d5da1ba3325769dc6f3f05928636e7c8e69bf688b78685e"
    "185adde9b88e6a053798904807cf5179bfab5203bf30588b74143f851ae9bfce2b7935f7cd5db050cf2a347408d1489ac4a6"
    "a1149fe1fcec9f4e99e1ebcb7f0164898f630d8ae1ff05d27af84cbcad707f45f590a6850045064db69dc841fe3886e9c3ee"
    "53083372c589aaf297abd310b6c7ec7b737fa127242299736268cbb68effc3f9b60d0c0b0b0b0a0a098b224f936caadf1702"
    "02020101010001010102020202030303040404040506050404040403030302010083b896fc070808090a090b0a0b0b0b0c0b"
    "0d0c0c0c0c0d0c0b080a080807012a06d304040505050605060507050605fff5fff51e963c95cd26e2a500003118cb800000"
    "461c956a0000ef2f2fef0000d570ce072a27c37f80807f00007f7f80ff817f1a002040819bb280b84480829ac600a300a212"
    "906501c2dc03518981bba031080e5831818d10c4b88019179519109a104c0483007901ac41bb4d0a200d";
  codec::Encoded enc;
  for (std::size_t i = 0; i + 1 < hex.size(); i += 2) enc.blob.push_back(std::byte(std::stoi(hex.substr(i, 2), nullptr, 16)));
  enc.checksum = 5373236972656225085ull;
  std::vector<double> v;
  for (int i = 0; i < 200; ++i) v.push_back(5.0 - 2.0 * std::cos(0.05 * i) + (i % 7 == 0 ? 1e-9 * i : 0.0));
  v[17] = std::numeric_limits<double>::quiet_NaN();
  v[18] = -0.0;
  v[19] = INFINITY;
  EXPECT_TRUE(same_bits(decode(enc, 200, 0, 200, nullptr, codec::kEncoding64k), v));
  EXPECT_TRUE(same_bits(decode(enc, 200, 15, 25, nullptr, codec::kEncoding64k), std::vector<double>(v.begin() + 15, v.begin() + 25)));
}

TEST(TraceCodec, DigestIsOfTheLittleEndianValues) {
  const std::vector<double> v{1.0, -2.5, 0.0};
  std::vector<std::byte> le(24);
  for (std::size_t i = 0; i < 3; ++i)
    for (int b = 0; b < 8; ++b) le[8 * i + b] = std::byte((std::bit_cast<std::uint64_t>(v[i]) >> (8 * b)) & 0xff);
  EXPECT_EQ(codec::digest(v), codec::xxh64(le));
  EXPECT_NE(codec::digest(v), codec::digest(std::vector<double>{1.0, -2.5, -0.0}));
}

}  // namespace

// The HIL protocol (server/hil/protocol.hpp): byte layout, round trip, malformed datagrams.
#include "hil/protocol.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

namespace {

using namespace pealab::hil;

Packet sample() {
  Packet m;
  m.type = MsgType::kBegin;
  m.seq = 0x01020304u;
  m.status = kBegun | kLockstep;
  m.t_host_ns = -1234567890123LL;
  m.t_far_ns = 0x0A0B0C0D0E0F1011LL;
  m.dac_code = 65535;
  m.adc_code = 0x8000;
  m.seed = 0xFFEEDDCCBBAA9988ULL;
  m.dt_s = 2e-4;
  return m;
}

TEST(HilProtocol, RoundTripKeepsEveryField) {
  for (auto type : {MsgType::kBegin, MsgType::kCommand, MsgType::kSafe, MsgType::kBeginAck, MsgType::kReply,
                    MsgType::kSafeAck}) {
    Packet m = sample();
    m.type = type;
    const Bytes b = encode(m);
    DecodeError err = DecodeError::kSize;
    const auto d = decode(b, &err);
    ASSERT_TRUE(d.has_value());
    EXPECT_EQ(err, DecodeError::kNone);
    EXPECT_EQ(d->type, m.type);
    EXPECT_EQ(d->seq, m.seq);
    EXPECT_EQ(d->status, m.status);
    EXPECT_EQ(d->t_host_ns, m.t_host_ns);
    EXPECT_EQ(d->t_far_ns, m.t_far_ns);
    EXPECT_EQ(d->dac_code, m.dac_code);
    EXPECT_EQ(d->adc_code, m.adc_code);
    EXPECT_EQ(d->seed, m.seed);
    EXPECT_EQ(d->dt_s, m.dt_s);  // the binary64 bit pattern, exactly
  }
}

TEST(HilProtocol, LayoutIsLittleEndianAtTheDocumentedOffsets) {
  const Bytes b = encode(sample());
  ASSERT_EQ(b.size(), 56u);
  EXPECT_EQ(b[0], 'P');
  EXPECT_EQ(b[1], 'E');
  EXPECT_EQ(b[2], 'A');
  EXPECT_EQ(b[3], 'L');
  EXPECT_EQ(b[4], 1);  // version 1, u16 LE
  EXPECT_EQ(b[5], 0);
  EXPECT_EQ(b[6], 0x01);  // kBegin
  EXPECT_EQ(b[7], 0);
  EXPECT_EQ(b[8], 0x04);  // seq 0x01020304 LE
  EXPECT_EQ(b[11], 0x01);
  EXPECT_EQ(b[12], kBegun | kLockstep);  // status
  EXPECT_EQ(b[24], 0x11);                // t_far_ns LE, low byte first
  EXPECT_EQ(b[31], 0x0A);
  EXPECT_EQ(b[32], 0xFF);  // dac_code 65535
  EXPECT_EQ(b[33], 0xFF);
  EXPECT_EQ(b[34], 0x00);
  EXPECT_EQ(b[37], 0x80);  // adc_code 0x8000
  EXPECT_EQ(b[40], 0x88);  // seed LE
  EXPECT_EQ(b[47], 0xFF);
  // dt 2e-4 = 0x3F2A36E2EB1C432D
  const std::uint8_t dt[8] = {0x2D, 0x43, 0x1C, 0xEB, 0xE2, 0x36, 0x2A, 0x3F};
  for (int i = 0; i < 8; ++i) EXPECT_EQ(b[48 + i], dt[i]) << i;
}

TEST(HilProtocol, RejectsWrongSizeMagicVersionAndType) {
  const Bytes good = encode(sample());
  DecodeError err = DecodeError::kNone;
  std::vector<std::uint8_t> shorter(good.begin(), good.end() - 1);
  EXPECT_FALSE(decode(shorter, &err));
  EXPECT_EQ(err, DecodeError::kSize);
  std::vector<std::uint8_t> longer(good.begin(), good.end());
  longer.push_back(0);
  EXPECT_FALSE(decode(longer, &err));
  EXPECT_EQ(err, DecodeError::kSize);
  EXPECT_FALSE(decode(std::span<const std::uint8_t>{}, &err));
  EXPECT_EQ(err, DecodeError::kSize);

  Bytes b = good;
  b[0] = 'X';
  EXPECT_FALSE(decode(b, &err));
  EXPECT_EQ(err, DecodeError::kMagic);
  b = good;
  b[4] = 2;
  EXPECT_FALSE(decode(b, &err));
  EXPECT_EQ(err, DecodeError::kVersion);
  b = good;
  b[5] = 1;  // version 257
  EXPECT_FALSE(decode(b, &err));
  EXPECT_EQ(err, DecodeError::kVersion);
  for (std::uint8_t t : {0x00, 0x04, 0x80, 0x84, 0xFF}) {
    b = good;
    b[6] = t;
    EXPECT_FALSE(decode(b, &err)) << int(t);
    EXPECT_EQ(err, DecodeError::kType);
  }
  EXPECT_EQ(to_string(DecodeError::kMagic), "wrong magic");
}

TEST(HilProtocol, ReservedByteIsIgnoredAndNaNDtSurvives) {
  Packet m = sample();
  m.dt_s = std::numeric_limits<double>::quiet_NaN();
  Bytes b = encode(m);
  b[7] = 0x5A;
  const auto d = decode(b);
  ASSERT_TRUE(d);
  EXPECT_TRUE(std::isnan(d->dt_s));  // the receiver validates dt itself (plantd rejects it)
}

}  // namespace

// The C far side (server/examples/far_side/far_side.c) against a scripted port: a clock the test
// moves, datagrams it queues, the replies and DAC writes it records. The wire format is checked
// byte for byte against server/hil/protocol.hpp, the C++ header the host side speaks.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <limits>
#include <random>
#include <vector>

#include "far_side.h"
#include "far_side_port.h"
#include "hil/protocol.hpp"

namespace {

// The scripted board.
struct FakePort {
  std::int64_t now = 1'000'000'000;
  std::deque<std::vector<std::uint8_t>> inbox;
  std::vector<std::vector<std::uint8_t>> sent;
  std::vector<std::uint32_t> dac_writes;
  std::vector<std::int64_t> dac_times;  // when each write happened
  std::vector<std::int64_t> receive_until;
  int ticks = 0, adc_reads = 0, events = 0, begins = 0;
  std::uint32_t adc = 1000;  // what the "ADC" converts to; the test sets it
  std::uint64_t begin_seed = 0;
  std::uint32_t begin_code = 0;
  double begin_dt = 0;
};
FakePort port;

}  // namespace

extern "C" {
int64_t fs_port_now_ns(void) { return port.now; }
long fs_port_receive(uint8_t* buf, size_t capacity, int64_t until_ns) {
  port.receive_until.push_back(until_ns);
  if (port.inbox.empty()) {
    if (until_ns > port.now) port.now = until_ns;  // nothing came: the wait ran to its end
    return -1;
  }
  const auto d = port.inbox.front();
  port.inbox.pop_front();
  std::memcpy(buf, d.data(), std::min(capacity, d.size()));
  return static_cast<long>(d.size());
}
void fs_port_send(const uint8_t* buf, size_t n) { port.sent.emplace_back(buf, buf + n); }
void fs_port_dac_write(uint32_t code) {
  port.dac_writes.push_back(code);
  port.dac_times.push_back(port.now);
}
uint32_t fs_port_adc_read(void) {
  ++port.adc_reads;
  return port.adc;
}
void fs_port_begin(uint64_t seed, uint32_t dac_code, double dt_s) {
  ++port.begins;
  port.begin_seed = seed;
  port.begin_code = dac_code;
  port.begin_dt = dt_s;
}
void fs_port_plant_tick(void) { ++port.ticks; }
void fs_port_event(enum fs_event event, const struct far_side*) {
  if (event == FS_EVENT_WATCHDOG) ++port.events;
}
}

namespace {

using pealab::hil::MsgType;
using pealab::hil::Packet;

constexpr std::int64_t kMs = 1'000'000;

std::vector<std::uint8_t> datagram(MsgType type, std::uint32_t seq, std::uint32_t dac = 0, double dt = 0.0,
                                   std::uint64_t seed = 0) {
  Packet p;
  p.type = type;
  p.seq = seq;
  p.dac_code = dac;
  p.dt_s = dt;
  p.seed = seed;
  p.t_host_ns = 777;
  const auto b = pealab::hil::encode(p);
  return {b.begin(), b.end()};
}

Packet last_reply() {
  EXPECT_FALSE(port.sent.empty());
  const auto p = pealab::hil::decode(port.sent.back());
  EXPECT_TRUE(p.has_value()) << "the far side sent a datagram the host cannot decode";
  return p.value_or(Packet{});
}

class FarSide : public ::testing::Test {
 protected:
  void SetUp() override {
    port = FakePort{};
    cfg_.dac_max_code = 65535;
    cfg_.adc_max_code = 65535;
    cfg_.safe_code = 0;
    cfg_.watchdog_ns = 100 * kMs;
    cfg_.watchdog_ramp_codes = 0;
    cfg_.lockstep = 1;
    ASSERT_EQ(far_side_init(&fs_, &cfg_), 0);
  }
  // Delivers one datagram through the loop (far_side_poll), the clock moved on by `after_ns` first.
  void deliver(const std::vector<std::uint8_t>& d, std::int64_t after_ns = 0) {
    port.now += after_ns;
    port.inbox.push_back(d);
    far_side_poll(&fs_, 20 * kMs);
  }
  void begin(std::uint32_t code = 30000, double dt = 2e-4, std::uint64_t seed = 9) {
    deliver(datagram(MsgType::kBegin, 41, code, dt, seed));
  }
  fs_config cfg_{};
  far_side fs_{};
};

TEST(FarSideWire, ConstantsAreTheProtocolHeaders) {
  EXPECT_EQ(FS_MAGIC, pealab::hil::kMagic);
  EXPECT_EQ(FS_VERSION, pealab::hil::kVersion);
  EXPECT_EQ(FS_PACKET_SIZE, pealab::hil::kPacketSize);
  EXPECT_EQ(FS_BEGIN, static_cast<int>(MsgType::kBegin));
  EXPECT_EQ(FS_COMMAND, static_cast<int>(MsgType::kCommand));
  EXPECT_EQ(FS_SAFE, static_cast<int>(MsgType::kSafe));
  EXPECT_EQ(FS_BEGIN_ACK, static_cast<int>(MsgType::kBeginAck));
  EXPECT_EQ(FS_REPLY, static_cast<int>(MsgType::kReply));
  EXPECT_EQ(FS_SAFE_ACK, static_cast<int>(MsgType::kSafeAck));
  EXPECT_EQ(FS_BEGUN, pealab::hil::kBegun);
  EXPECT_EQ(FS_WATCHDOG_SAFE, pealab::hil::kWatchdogSafe);
  EXPECT_EQ(FS_SAFE_FLAG, pealab::hil::kSafe);
  EXPECT_EQ(FS_ADC_OVERRANGE, pealab::hil::kAdcOverrange);
  EXPECT_EQ(FS_DAC_CLAMPED, pealab::hil::kDacClamped);
  EXPECT_EQ(FS_LOCKSTEP, pealab::hil::kLockstep);
}

TEST(FarSideWire, EncodeAndDecodeAgreeWithTheCppHeaderByteForByte) {
  std::mt19937_64 rng(5);
  const MsgType types[] = {MsgType::kBegin, MsgType::kCommand, MsgType::kSafe,
                           MsgType::kBeginAck, MsgType::kReply, MsgType::kSafeAck};
  for (int i = 0; i < 2000; ++i) {
    Packet p;
    p.type = types[i % 6];
    p.seq = static_cast<std::uint32_t>(rng());
    p.status = static_cast<std::uint32_t>(rng());
    p.t_host_ns = static_cast<std::int64_t>(rng());
    p.t_far_ns = static_cast<std::int64_t>(rng());
    p.dac_code = static_cast<std::uint32_t>(rng());
    p.adc_code = static_cast<std::uint32_t>(rng());
    p.seed = rng();
    const std::uint64_t bits = rng();
    std::memcpy(&p.dt_s, &bits, sizeof bits);  // any bit pattern, NaNs included
    const auto cpp = pealab::hil::encode(p);
    fs_packet c{};
    ASSERT_EQ(fs_decode(cpp.data(), cpp.size(), &c), FS_OK);
    EXPECT_EQ(c.type, static_cast<std::uint8_t>(p.type));
    EXPECT_EQ(c.seq, p.seq);
    EXPECT_EQ(c.status, p.status);
    EXPECT_EQ(c.t_host_ns, p.t_host_ns);
    EXPECT_EQ(c.t_far_ns, p.t_far_ns);
    EXPECT_EQ(c.dac_code, p.dac_code);
    EXPECT_EQ(c.adc_code, p.adc_code);
    EXPECT_EQ(c.seed, p.seed);
    EXPECT_EQ(std::memcmp(&c.dt_s, &p.dt_s, sizeof bits), 0);
    std::uint8_t out[FS_PACKET_SIZE];
    fs_encode(&c, out);
    EXPECT_EQ(std::memcmp(out, cpp.data(), FS_PACKET_SIZE), 0) << "message " << i;
  }
}

TEST(FarSideWire, RefusesWhatTheHeaderRefuses) {
  auto good = datagram(MsgType::kCommand, 1);
  fs_packet c{};
  EXPECT_EQ(fs_decode(good.data(), 55, &c), FS_ERR_SIZE);
  auto bad = good;
  bad[0] ^= 1;
  EXPECT_EQ(fs_decode(bad.data(), bad.size(), &c), FS_ERR_MAGIC);
  bad = good;
  bad[4] = 2;
  EXPECT_EQ(fs_decode(bad.data(), bad.size(), &c), FS_ERR_VERSION);
  bad = good;
  bad[6] = 0x04;
  EXPECT_EQ(fs_decode(bad.data(), bad.size(), &c), FS_ERR_TYPE);
}

TEST(FarSideConfig, RefusesUnusableConverters) {
  far_side fs{};
  const fs_config good{.dac_max_code = 65535, .adc_max_code = 65535, .safe_code = 0, .watchdog_ns = 0,
                       .watchdog_ramp_codes = 0, .lockstep = 1};
  fs_config c = good;
  EXPECT_EQ(far_side_init(&fs, &c), 0);
  c.safe_code = 70000;
  EXPECT_EQ(far_side_init(&fs, &c), -1);
  c = good;
  c.dac_max_code = 0;
  EXPECT_EQ(far_side_init(&fs, &c), -1);
  c = good;
  c.watchdog_ns = -1;
  EXPECT_EQ(far_side_init(&fs, &c), -1);
}

TEST_F(FarSide, BeginHoldsItsCodeAndAcksWithSampleZero) {
  port.adc = 16000;
  begin(30000, 2e-4, 9);
  EXPECT_EQ(port.begins, 1);
  EXPECT_EQ(port.begin_code, 30000u);
  EXPECT_EQ(port.begin_seed, 9u);
  EXPECT_EQ(port.begin_dt, 2e-4);
  EXPECT_EQ(port.ticks, 0) << "sample 0 is measured where the plant is, not one period on";
  ASSERT_EQ(port.sent.size(), 1u);
  const Packet a = last_reply();
  EXPECT_EQ(a.type, MsgType::kBeginAck);
  EXPECT_EQ(a.seq, 41u) << "the ack echoes the begin's seq";
  EXPECT_EQ(a.t_host_ns, 777) << "and its host time";
  EXPECT_EQ(a.adc_code, 16000u);
  EXPECT_EQ(a.dac_code, 30000u);
  EXPECT_EQ(a.status, FS_BEGUN | FS_LOCKSTEP);
  EXPECT_EQ(a.t_far_ns, port.now);
}

TEST_F(FarSide, LockstepCommandWritesTheDacAdvancesOneSampleAndMeasures) {
  begin();
  for (std::uint32_t k = 0; k < 5; ++k) {
    port.adc = 20000 + k;
    deliver(datagram(MsgType::kCommand, k, 31000 + k), 200'000);
    const Packet r = last_reply();
    EXPECT_EQ(r.type, MsgType::kReply);
    EXPECT_EQ(r.seq, k);
    EXPECT_EQ(r.dac_code, 31000 + k);
    EXPECT_EQ(r.adc_code, 20000 + k);
    EXPECT_EQ(r.status, FS_BEGUN | FS_LOCKSTEP);
  }
  EXPECT_EQ(port.ticks, 5);
  EXPECT_EQ(port.adc_reads, 6) << "one conversion for sample 0, then one per command";
  EXPECT_EQ(port.dac_writes, (std::vector<std::uint32_t>{31000, 31001, 31002, 31003, 31004}));
}

TEST_F(FarSide, ACodeBeyondTheDacIsClampedAndFlagged) {
  begin(70000);
  EXPECT_EQ(port.begin_code, 65535u);
  EXPECT_NE(last_reply().status & FS_DAC_CLAMPED, 0u);
  deliver(datagram(MsgType::kCommand, 0, 0xFFFFFFFFu));
  EXPECT_EQ(port.dac_writes.back(), 65535u);
  EXPECT_EQ(last_reply().dac_code, 65535u);
  EXPECT_NE(last_reply().status & FS_DAC_CLAMPED, 0u);
  deliver(datagram(MsgType::kCommand, 1, 65535));
  EXPECT_EQ(last_reply().status & FS_DAC_CLAMPED, 0u) << "the last code itself is not clamped";
}

TEST_F(FarSide, AMeasurementAtEitherAdcRailIsFlagged) {
  begin();
  for (std::uint32_t code : {0u, 65535u, 1u, 65534u}) {
    port.adc = code;
    deliver(datagram(MsgType::kCommand, code, 30000));
    const bool rail = code == 0 || code == 65535;
    EXPECT_EQ((last_reply().status & FS_ADC_OVERRANGE) != 0, rail) << "ADC code " << code;
  }
}

TEST_F(FarSide, TheWatchdogTakesTheOutputSafeAfterWOfSilenceAndHoldsItUntilTheNextBegin) {
  cfg_.safe_code = 1234;
  ASSERT_EQ(far_side_init(&fs_, &cfg_), 0);
  begin();
  deliver(datagram(MsgType::kCommand, 0, 40000), 1 * kMs);
  const std::int64_t last_command = port.now;
  // Silence: the loop's wait ends at the watchdog's deadline, not later.
  far_side_poll(&fs_, 1000 * kMs);
  EXPECT_EQ(port.receive_until.back(), last_command + 100 * kMs);
  EXPECT_EQ(port.events, 1);
  EXPECT_EQ(port.dac_writes.back(), 1234u);
  EXPECT_EQ(fs_.counters.watchdog_trips, 1u);
  // Commands are answered (the host learns why) but no longer move the output.
  deliver(datagram(MsgType::kCommand, 1, 50000));
  EXPECT_EQ(port.dac_writes.back(), 1234u);
  EXPECT_EQ(last_reply().dac_code, 1234u);
  EXPECT_NE(last_reply().status & FS_WATCHDOG_SAFE, 0u);
  far_side_poll(&fs_, 1000 * kMs);
  EXPECT_EQ(port.events, 1) << "one trip, one event";
  // A begin re-arms it and clears the flag.
  begin(30000);
  EXPECT_EQ(last_reply().status & FS_WATCHDOG_SAFE, 0u);
  deliver(datagram(MsgType::kCommand, 0, 50000));
  EXPECT_EQ(port.dac_writes.back(), 50000u);
}

TEST_F(FarSide, TheWatchdogRampsToSafeNoFasterThanItsCodesPerPeriod) {
  cfg_.safe_code = 1000;
  cfg_.watchdog_ramp_codes = 3000;
  ASSERT_EQ(far_side_init(&fs_, &cfg_), 0);
  begin(30000, 1e-3);
  deliver(datagram(MsgType::kCommand, 0, 40000));
  const auto before = static_cast<std::ptrdiff_t>(port.dac_writes.size());
  for (int i = 0; i < 40; ++i) {
    far_side_poll(&fs_, 1000 * kMs);
    if (i == 5) deliver(datagram(MsgType::kCommand, 1, 60000));  // ignored: the output is going safe
  }
  const std::vector<std::uint32_t> ramp(port.dac_writes.begin() + before, port.dac_writes.end());
  const std::vector<std::int64_t> at(port.dac_times.begin() + before, port.dac_times.end());
  ASSERT_EQ(ramp.size(), 13u) << "40000 -> 1000 in steps of at most 3000 codes";
  std::uint32_t last = 40000;
  for (std::size_t i = 0; i < ramp.size(); ++i) {
    EXPECT_LE(last - ramp[i], 3000u) << "step " << i;
    EXPECT_LT(ramp[i], last);
    if (i > 0) {
      EXPECT_GE(at[i] - at[i - 1], 1 * kMs) << "one step per period at most";
    }
    last = ramp[i];
  }
  EXPECT_EQ(ramp.back(), 1000u);
  EXPECT_EQ(port.events, 1);
  EXPECT_NE(last_reply().status & FS_WATCHDOG_SAFE, 0u);
  // After a 1 s stall the ramp still moves one step, not a hundred.
  cfg_.safe_code = 0;
  ASSERT_EQ(far_side_init(&fs_, &cfg_), 0);
  begin(30000, 1e-3);
  port.now += 200 * kMs;
  far_side_service(&fs_, port.now);  // trips, first step
  const std::uint32_t first = port.dac_writes.back();
  port.now += 1000 * kMs;
  far_side_service(&fs_, port.now);
  EXPECT_EQ(first - port.dac_writes.back(), 3000u);
}

TEST_F(FarSide, TheWatchdogDoesNotTripWhileCommandsComeWithinW) {
  begin();
  for (std::uint32_t k = 0; k < 50; ++k) deliver(datagram(MsgType::kCommand, k, 30000), 99 * kMs);
  EXPECT_EQ(port.events, 0);
  EXPECT_EQ(fs_.counters.watchdog_trips, 0u);
}

TEST_F(FarSide, ASafeMessageHoldsItsCodeAndDisarmsTheWatchdog) {
  begin();
  deliver(datagram(MsgType::kCommand, 0, 40000));
  deliver(datagram(MsgType::kSafe, 0, 2000));
  const Packet a = last_reply();
  EXPECT_EQ(a.type, MsgType::kSafeAck);
  EXPECT_EQ(a.dac_code, 2000u);
  EXPECT_NE(a.status & FS_SAFE_FLAG, 0u);
  for (int i = 0; i < 5; ++i) far_side_poll(&fs_, 1000 * kMs);  // 5 s of silence after the end of a run
  EXPECT_EQ(port.events, 0);
  deliver(datagram(MsgType::kCommand, 1, 50000));
  EXPECT_EQ(port.dac_writes.back(), 2000u) << "a stray command after safe does not move the output";
}

TEST_F(FarSide, NothingIsAnsweredThatTheProtocolRefuses) {
  auto cmd = datagram(MsgType::kCommand, 3, 100);
  deliver(cmd);  // before any begin: nothing to command
  deliver({});
  deliver(std::vector<std::uint8_t>(cmd.begin(), cmd.end() - 1));
  auto longer = cmd;
  longer.push_back(0);
  deliver(longer);
  for (double dt : {0.0, -1e-3, 11.0, std::numeric_limits<double>::quiet_NaN(), std::numeric_limits<double>::infinity()})
    deliver(datagram(MsgType::kBegin, 1, 100, dt));
  deliver(datagram(MsgType::kReply, 1));
  EXPECT_TRUE(port.sent.empty());
  EXPECT_TRUE(port.dac_writes.empty());
  EXPECT_EQ(fs_.counters.rejected, 9u);
  EXPECT_EQ(port.begins, 0);
}

TEST_F(FarSide, FreeRunningSamplesOnItsOwnClockAndResynchronisesAfterAStall) {
  cfg_.lockstep = 0;
  ASSERT_EQ(far_side_init(&fs_, &cfg_), 0);
  begin(30000, 1e-3);
  EXPECT_EQ(last_reply().status & FS_LOCKSTEP, 0u);
  const std::int64_t t0 = port.now;
  far_side_poll(&fs_, 20 * kMs);
  EXPECT_EQ(port.receive_until.back(), t0 + 1 * kMs) << "the wait ends at the next sample tick";
  EXPECT_EQ(port.ticks, 1);
  for (int i = 0; i < 9; ++i) far_side_poll(&fs_, 20 * kMs);
  EXPECT_EQ(port.ticks, 10);
  // A command is answered at once with the latest sample; it does not tick the plant.
  port.adc = 4242;
  port.now += 300'000;
  deliver(datagram(MsgType::kCommand, 0, 31000));
  EXPECT_EQ(port.ticks, 10);
  EXPECT_EQ(last_reply().dac_code, 31000u);
  // A 1 s stall (the board was halted): one tick, not a thousand replayed ones.
  port.now += 1000 * kMs;
  far_side_service(&fs_, port.now);
  EXPECT_EQ(port.ticks, 11);
}

}  // namespace

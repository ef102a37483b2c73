#pragma once
// The pealab hardware-in-the-loop protocol, version 1: what the `udp` stage backend (UdpStageIo)
// speaks to the far side (`pealab plantd`, or a microcontroller/FPGA driving a real stage).
// This header is the specification; web/docs/reference/hil-protocol.md repeats it.
//
// Transport: UDP datagrams, one message per datagram, every message exactly kPacketSize = 56
// bytes. All integers little-endian; f64 is IEEE-754 binary64 stored little-endian (its bit
// pattern as a u64). A receiver drops (and may count) any datagram of another size, magic or
// version, or of an unknown type; it never answers one.
//
//   offset size type  field       meaning
//   0      4    u32   magic       0x4C414550: the bytes 'P' 'E' 'A' 'L'
//   4      2    u16   version     1
//   6      1    u8    type        MsgType below
//   7      1    u8    reserved    0 (ignored by receivers)
//   8      4    u32   seq         sample index k of the command (replies: k of the command answered)
//   12     4    u32   status      far side's Status flags (0 in host -> far messages)
//   16     8    i64   t_host_ns   host's clock when it sent the message; replies echo it unchanged
//                                  (so the host computes the round trip on its own clock)
//   24     8    i64   t_far_ns    far side's own clock (ns, any epoch) when it sent the reply; 0 from the host
//   32     4    u32   dac_code    command: DAC code to hold; begin: DAC code of u_hold; safe: DAC code of
//                                  safe_u; replies: the DAC code the far side is applying now
//   36     4    u32   adc_code    replies: the ADC code of the measurement; 0 from the host
//   40     8    u64   seed        begin: noise seed (an emulator uses it; hardware ignores it); else 0
//   48     8    f64   dt_s        begin: sample period (s); else 0
//
// Messages (host -> far side; far side -> host):
//   kBegin   (1) -> kBeginAck (0x81): reset the run, hold dac_code; the ack's adc_code is the
//                   measurement of sample 0. Sets kBegun; clears kWatchdogSafe and kSafe.
//   kCommand (2) -> kReply    (0x82): hold dac_code from now on. The reply to command k carries the
//                   measurement the host uses at sample k+1 (lockstep: exactly the sample after k;
//                   free-running: the far side's latest sample).
//   kSafe    (3) -> kSafeAck  (0x83): take the output to dac_code now and stay there until the next
//                   begin; sets kSafe.
//
// Semantics the far side implements:
//   - lockstep (an emulator): each command advances the plant exactly one sample of dt, so a run
//     through the link equals the in-process simulation bit for bit.
//   - free-running (real hardware): the far side samples on its own clock; the DAC holds the last
//     command; a reply is sent as soon as a command arrives, with the latest ADC sample.
//   - watchdog: when no begin/command arrives for W ms while a run is active, the far side takes
//     its output to the safe value on its own and sets kWatchdogSafe (until the next begin).
//   - every reply carries the DAC code the far side applies *now* and its status flags; the host
//     checks both at every sample (server/stages/hardware_stage.hpp):
//       during a run, kWatchdogSafe, kSafe, a missing kBegun, kAdcOverrange, kDacClamped and any
//       fault flag (bits 6-15) fault the run at that sample, with a reason naming the flag; a
//       dac_code more than one code away from the command it answers, for safety.max_lost
//       samples in a row, faults it too ("applied DAC code differs from the command");
//       an ADC code of 0 or 2^bits - 1 is clipped, not measured: the run faults ("measurement at
//       the ADC rail"), whether or not kAdcOverrange is set;
//       idle (the kSafeAck of an e-stop or a reset), kAdcOverrange, kDacClamped and bits 6-15 are
//       "a fault still reported": POST /api/estop/reset is refused while one is set.
//     A far side sets kFarFault for a fault of its own (amplifier overtemperature, sensor error,
//     firmware) and keeps it set in every reply while the condition lasts. Bits 7-15 are reserved
//     for more fault flags (a host faults on any it does not know); bits 16-31 are reserved for
//     information (a host ignores the ones it does not know).
#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <optional>
#include <span>
#include <string_view>

namespace pealab::hil {

inline constexpr std::uint32_t kMagic = 0x4C414550u;  // "PEAL" in memory order
inline constexpr std::uint16_t kVersion = 1;
inline constexpr std::size_t kPacketSize = 56;

/// Message types: host -> far side below 0x80, replies have the high bit set.
enum class MsgType : std::uint8_t {
  kBegin = 0x01,
  kCommand = 0x02,
  kSafe = 0x03,
  kBeginAck = 0x81,
  kReply = 0x82,
  kSafeAck = 0x83,
};

/// Status flags of a reply (bits of `status`).
enum Status : std::uint32_t {
  kBegun = 1u << 0,         ///< a run is active: begin was acknowledged
  kWatchdogSafe = 1u << 1,  ///< the watchdog tripped: the output went to the safe value on its own
  kSafe = 1u << 2,          ///< the output is at the safe value after a kSafe message
  kAdcOverrange = 1u << 3,  ///< the measurement was clamped to the ADC's first or last code
  kDacClamped = 1u << 4,    ///< the commanded code was beyond the DAC's codes and was clamped
  kLockstep = 1u << 5,      ///< the far side advances one sample per command (an emulator)
  kFarFault = 1u << 6,      ///< a fault of the far side's own (amplifier, sensor, firmware): while it lasts
};

/// Bits 7..15: reserved fault flags (a host treats any of them as a fault).
inline constexpr std::uint32_t kReservedFaults = 0xFF80u;

/// One message, decoded.
struct Packet {
  MsgType type = MsgType::kCommand;
  std::uint32_t seq = 0;
  std::uint32_t status = 0;
  std::int64_t t_host_ns = 0;
  std::int64_t t_far_ns = 0;
  std::uint32_t dac_code = 0;
  std::uint32_t adc_code = 0;
  std::uint64_t seed = 0;
  double dt_s = 0.0;
};

using Bytes = std::array<std::uint8_t, kPacketSize>;

namespace detail {
inline void put_u16(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}
inline void put_u32(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline void put_u64(std::uint8_t* p, std::uint64_t v) noexcept {
  for (int i = 0; i < 8; ++i) p[i] = static_cast<std::uint8_t>(v >> (8 * i));
}
inline std::uint16_t get_u16(const std::uint8_t* p) noexcept {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint32_t get_u32(const std::uint8_t* p) noexcept {
  std::uint32_t v = 0;
  for (int i = 0; i < 4; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}
inline std::uint64_t get_u64(const std::uint8_t* p) noexcept {
  std::uint64_t v = 0;
  for (int i = 0; i < 8; ++i) v |= static_cast<std::uint64_t>(p[i]) << (8 * i);
  return v;
}
inline bool known_type(std::uint8_t t) noexcept {
  return t == 0x01 || t == 0x02 || t == 0x03 || t == 0x81 || t == 0x82 || t == 0x83;
}
}  // namespace detail

/// Encodes a message into its 56 bytes (byte by byte, so the result is independent of the host's
/// endianness and of struct layout). Never allocates.
inline Bytes encode(const Packet& m) noexcept {
  using namespace detail;
  Bytes b{};
  put_u32(&b[0], kMagic);
  put_u16(&b[4], kVersion);
  b[6] = static_cast<std::uint8_t>(m.type);
  b[7] = 0;
  put_u32(&b[8], m.seq);
  put_u32(&b[12], m.status);
  put_u64(&b[16], static_cast<std::uint64_t>(m.t_host_ns));
  put_u64(&b[24], static_cast<std::uint64_t>(m.t_far_ns));
  put_u32(&b[32], m.dac_code);
  put_u32(&b[36], m.adc_code);
  put_u64(&b[40], m.seed);
  std::uint64_t dt_bits = 0;
  static_assert(sizeof(dt_bits) == sizeof(m.dt_s));
  std::memcpy(&dt_bits, &m.dt_s, sizeof(dt_bits));
  put_u64(&b[48], dt_bits);
  return b;
}

/// Why a datagram was rejected (decode's error).
enum class DecodeError { kNone, kSize, kMagic, kVersion, kType };

/// A short name for a DecodeError, for counters and logs outside the real-time path.
inline std::string_view to_string(DecodeError e) noexcept {
  switch (e) {
    case DecodeError::kNone: return "ok";
    case DecodeError::kSize: return "wrong size";
    case DecodeError::kMagic: return "wrong magic";
    case DecodeError::kVersion: return "unsupported version";
    case DecodeError::kType: return "unknown message type";
  }
  return "?";
}

/// Decodes one datagram; nullopt (and `error`, when given) for a wrong size, magic, version or
/// type. Never allocates.
inline std::optional<Packet> decode(std::span<const std::uint8_t> bytes, DecodeError* error = nullptr) noexcept {
  using namespace detail;
  auto fail = [&](DecodeError e) -> std::optional<Packet> {
    if (error) *error = e;
    return std::nullopt;
  };
  if (bytes.size() != kPacketSize) return fail(DecodeError::kSize);
  const std::uint8_t* p = bytes.data();
  if (get_u32(p) != kMagic) return fail(DecodeError::kMagic);
  if (get_u16(p + 4) != kVersion) return fail(DecodeError::kVersion);
  if (!known_type(p[6])) return fail(DecodeError::kType);
  Packet m;
  m.type = static_cast<MsgType>(p[6]);
  m.seq = get_u32(p + 8);
  m.status = get_u32(p + 12);
  m.t_host_ns = static_cast<std::int64_t>(get_u64(p + 16));
  m.t_far_ns = static_cast<std::int64_t>(get_u64(p + 24));
  m.dac_code = get_u32(p + 32);
  m.adc_code = get_u32(p + 36);
  m.seed = get_u64(p + 40);
  const std::uint64_t dt_bits = get_u64(p + 48);
  std::memcpy(&m.dt_s, &dt_bits, sizeof(dt_bits));
  if (error) *error = DecodeError::kNone;
  return m;
}

}  // namespace pealab::hil

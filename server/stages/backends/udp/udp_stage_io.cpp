#include "stages/backends/udp/udp_stage_io.hpp"

#include <sys/socket.h>
#include <sys/uio.h>
#include <time.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <limits>
#include <stdexcept>

#include "hil/protocol.hpp"

namespace pealab::stages::udp {

using hil::monotonic_ns;
using hil::wait_readable;
using namespace hil;  // the protocol's names

namespace {
constexpr std::int64_t kResendNs = 100'000'000;     // begin is resent every 100 ms until acked
constexpr std::int64_t kSafeResendNs = 50'000'000;  // safe every 50 ms

std::string errno_text() { return std::strerror(errno); }

std::string seconds_text(double s) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%g", s);
  return buf;
}

// When the datagram reached the host, on CLOCK_MONOTONIC: the kernel's SO_TIMESTAMPNS stamp
// (CLOCK_REALTIME) moved by the realtime - monotonic offset of this instant; now without one.
std::int64_t arrival_ns(const msghdr& msg) noexcept {
  const std::int64_t mono = monotonic_ns();
  for (const cmsghdr* c = CMSG_FIRSTHDR(&msg); c != nullptr; c = CMSG_NXTHDR(const_cast<msghdr*>(&msg), const_cast<cmsghdr*>(c))) {
    if (c->cmsg_level == SOL_SOCKET && c->cmsg_type == SCM_TIMESTAMPNS) {
      timespec stamp{}, real{};
      std::memcpy(&stamp, CMSG_DATA(c), sizeof(stamp));
      clock_gettime(CLOCK_REALTIME, &real);
      const std::int64_t real_ns = static_cast<std::int64_t>(real.tv_sec) * 1'000'000'000 + real.tv_nsec;
      const std::int64_t stamp_ns = static_cast<std::int64_t>(stamp.tv_sec) * 1'000'000'000 + stamp.tv_nsec;
      const std::int64_t t = stamp_ns - (real_ns - mono);
      return t <= mono ? t : mono;
    }
  }
  return mono;
}
}  // namespace

const char* status_fault(std::uint32_t status, bool in_run, bool code_at_rail) noexcept {
  // Current conditions first: they fault a run and refuse a reset alike.
  if ((status & kAdcOverrange) && !code_at_rail) return "far side: ADC overrange (its sensor is beyond its range)";
  if (status & kDacClamped) return "far side: DAC code clamped (calibration.dac does not match the far side's DAC)";
  if (status & kFarFault) return "far side: fault reported (status bit 6)";
  if (status & kReservedFaults) return "far side: unknown fault flag (status bits 7-15)";
  if (!in_run) return nullptr;
  // States a run must not meet: the far side no longer follows the commands.
  if (status & kWatchdogSafe) return "far side: watchdog tripped, output safe";
  if (status & kSafe) return "far side: output held safe (after a safe message)";
  if (!(status & kBegun)) return "far side: no run active (it restarted or never began)";
  return nullptr;
}

UdpStageIo::UdpStageIo(UdpSettings settings, Calibration calibration)
    : settings_(std::move(settings)),
      calibration_(calibration),
      dac_(calibration.dac),
      adc_(calibration.adc),
      peer_(resolve_address(settings_.address, "udp address")) {
  if (!std::isfinite(calibration_.um_per_v) || !std::isfinite(calibration_.offset_um))
    throw std::invalid_argument("udp calibration: um_per_v and offset_um must be finite");
}

UdpStageIo::~UdpStageIo() { close(); }

void UdpStageIo::open() {
  if (fd_ >= 0) return;
  fd_ = ::socket(peer_.family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("udp " + settings_.address + ": cannot create a socket: " + errno_text());
  // connect(): send() goes to the far side and recv() accepts datagrams from it only.
  // Kernel receive timestamps: the round trip ends when the reply reached the host, not when
  // the loop got round to reading it (a free-running far side answers within the period).
  const int on = 1;
  (void)::setsockopt(fd_, SOL_SOCKET, SO_TIMESTAMPNS, &on, sizeof(on));
  if (::connect(fd_, reinterpret_cast<const sockaddr*>(&peer_.storage), peer_.length) != 0) {
    const std::string why = errno_text();
    ::close(fd_);
    fd_ = -1;
    throw std::runtime_error("udp " + settings_.address + ": cannot connect: " + why);
  }
}

IoSample UdpStageIo::decode_measurement(std::uint32_t status, std::uint32_t adc_code, std::uint32_t dac_code,
                                        std::int64_t round_trip_ns, bool in_run) const noexcept {
  IoSample s;
  s.ok = true;
  s.x_um = calibration_.offset_um + calibration_.um_per_v * adc_.volts(adc_code);
  s.round_trip_ns = round_trip_ns;
  s.status = status;
  s.at_rail = adc_.at_rail(adc_code);
  s.far_fault = status_fault(status, in_run, s.at_rail);
  s.applied_code = dac_code;
  s.commanded_code = last_code_.load(std::memory_order_relaxed);
  return s;
}

void UdpStageIo::begin(std::uint64_t seed, double u_hold, double dt_s) {
  if (fd_ < 0) throw std::runtime_error("udp " + settings_.address + ": begin() before open()");
  sent_ = received_ = late_ = lost_ = rejected_ = 0;
  last_status_ = 0;
  late_fault_ = nullptr;
  // Drop whatever a previous run or an e-stop left in the socket.
  std::uint8_t buf[kPacketSize + 1];
  while (::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT) >= 0 || errno == ECONNREFUSED) {
  }
  static std::atomic<std::uint32_t> nonce{1};
  Packet m;
  m.type = MsgType::kBegin;
  m.seq = nonce.fetch_add(1);  // the ack echoes it: a stale ack of another begin is not taken
  m.dac_code = dac_.code(u_hold);
  m.seed = seed;
  m.dt_s = dt_s;
  last_code_.store(m.dac_code, std::memory_order_relaxed);
  const std::int64_t give_up = monotonic_ns() + static_cast<std::int64_t>(begin_timeout_s_ * 1e9);
  std::int64_t next_send = 0;
  bool refused = false;
  while (monotonic_ns() < give_up) {
    if (monotonic_ns() >= next_send) {
      m.t_host_ns = monotonic_ns();
      const Bytes b = encode(m);
      (void)::send(fd_, b.data(), b.size(), 0);
      next_send = m.t_host_ns + kResendNs;
    }
    if (!wait_readable(fd_, std::min(next_send, give_up))) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
    if (n < 0) {
      refused = refused || errno == ECONNREFUSED;
      continue;
    }
    const auto r = decode({buf, static_cast<std::size_t>(n)});
    if (!r) {
      ++rejected_;
      continue;
    }
    if (r->type != MsgType::kBeginAck || r->seq != m.seq) continue;
    sample0_ = decode_measurement(r->status, r->adc_code, r->dac_code, monotonic_ns() - r->t_host_ns, true);
    last_status_ = r->status;
    return;
  }
  throw std::runtime_error("udp " + settings_.address + ": no begin acknowledgement within " +
                           seconds_text(begin_timeout_s_) + " s" +
                           (refused ? " (connection refused: nothing listens there)"
                                    : " (is pealab plantd or the stage's firmware listening?)"));
}

IoSample UdpStageIo::read(std::int64_t k, std::int64_t deadline_ns) noexcept {
  if (k <= 0) {
    ++received_;
    return sample0_;
  }
  const auto expected = static_cast<std::uint32_t>(k - 1);
  std::int64_t until = deadline_ns;
  if (settings_.reply_timeout_s >= 0.0) {
    const std::int64_t t = last_send_ns_ + static_cast<std::int64_t>(settings_.reply_timeout_s * 1e9);
    if (t < until) until = t;
  }
  std::uint8_t buf[kPacketSize + 1];
  alignas(cmsghdr) std::uint8_t control[CMSG_SPACE(sizeof(timespec))];
  for (;;) {
    iovec iov{buf, sizeof(buf)};
    msghdr msg{};
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = control;
    msg.msg_controllen = sizeof(control);
    const ssize_t n = ::recvmsg(fd_, &msg, MSG_DONTWAIT);
    if (n >= 0) {
      const auto r = decode({buf, static_cast<std::size_t>(n)});
      if (!r) {
        rejected_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (r->type != MsgType::kReply) continue;  // acks of begin/safe: not a measurement
      const auto behind = static_cast<std::int32_t>(expected - r->seq);  // wrap-safe
      if (behind > 0) {  // the reply to an older command: its sample's deadline has passed
        late_.fetch_add(1, std::memory_order_relaxed);
        if (const char* f = status_fault(r->status, true, adc_.at_rail(r->adc_code))) late_fault_ = f;
        continue;
      }
      if (behind < 0) continue;  // a reply to a command not sent yet: not ours
      received_.fetch_add(1, std::memory_order_relaxed);
      last_status_.store(r->status, std::memory_order_relaxed);
      IoSample s = decode_measurement(r->status, r->adc_code, r->dac_code, arrival_ns(msg) - r->t_host_ns, true);
      if (!s.far_fault && late_fault_) s.far_fault = late_fault_;
      late_fault_ = nullptr;
      return s;
    }
    if (errno != EAGAIN && errno != EWOULDBLOCK && errno != EINTR && errno != ECONNREFUSED) {
      lost_.fetch_add(1, std::memory_order_relaxed);  // a broken socket: nothing will arrive
      return lost();
    }
    if (errno == EAGAIN || errno == EWOULDBLOCK) {
      if (!wait_readable(fd_, until)) {
        lost_.fetch_add(1, std::memory_order_relaxed);
        return lost();
      }
    }
  }
}

IoSample UdpStageIo::lost() noexcept {
  IoSample s;  // no measurement; a fault a late reply carried still travels
  s.far_fault = late_fault_;
  late_fault_ = nullptr;
  return s;
}

double UdpStageIo::write(std::int64_t k, double u_v) noexcept {
  Packet m;
  m.type = MsgType::kCommand;
  m.seq = static_cast<std::uint32_t>(k);
  m.dac_code = dac_.code(u_v);
  m.t_host_ns = monotonic_ns();
  const Bytes b = encode(m);
  if (fd_ >= 0) (void)::send(fd_, b.data(), b.size(), MSG_DONTWAIT);
  last_send_ns_ = m.t_host_ns;
  last_code_.store(m.dac_code, std::memory_order_relaxed);
  sent_.fetch_add(1, std::memory_order_relaxed);
  return dac_.volts(m.dac_code);
}

double UdpStageIo::dac_within(double u_v, double lo, double hi) const noexcept {
  const std::uint32_t c = dac_.code_within(u_v, lo, hi);
  return c > dac_.max_code() ? std::numeric_limits<double>::quiet_NaN() : dac_.volts(c);
}

std::optional<IoSample> UdpStageIo::hold_safe(double u_v, double timeout_s) noexcept {
  if (fd_ < 0) return std::nullopt;
  Packet m;
  m.type = MsgType::kSafe;
  m.dac_code = dac_.code(u_v);
  last_code_.store(m.dac_code, std::memory_order_relaxed);
  const std::int64_t start = monotonic_ns();
  const std::int64_t give_up = start + static_cast<std::int64_t>(std::max(0.0, timeout_s) * 1e9);
  std::int64_t next_send = 0;
  std::uint8_t buf[kPacketSize + 1];
  do {
    const std::int64_t now = monotonic_ns();
    if (now >= next_send) {
      m.t_host_ns = now;
      const Bytes b = encode(m);
      (void)::send(fd_, b.data(), b.size(), MSG_DONTWAIT);
      next_send = now + kSafeResendNs;
    }
    if (!wait_readable(fd_, std::min(next_send, give_up))) continue;
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof(buf), MSG_DONTWAIT);
      if (n < 0) break;
      const auto r = decode({buf, static_cast<std::size_t>(n)});
      if (!r) {
        rejected_.fetch_add(1, std::memory_order_relaxed);
        continue;
      }
      if (r->type != MsgType::kSafeAck) continue;  // replies to commands of the run: stale now
      last_status_.store(r->status, std::memory_order_relaxed);
      return decode_measurement(r->status, r->adc_code, r->dac_code, monotonic_ns() - r->t_host_ns, false);
    }
  } while (monotonic_ns() < give_up);
  return std::nullopt;
}

IoCounters UdpStageIo::counters() const noexcept {
  IoCounters c;
  c.sent = sent_.load(std::memory_order_relaxed);
  c.received = received_.load(std::memory_order_relaxed);
  c.late = late_.load(std::memory_order_relaxed);
  c.lost = lost_.load(std::memory_order_relaxed);
  return c;
}

void UdpStageIo::close() noexcept {
  if (fd_ < 0) return;
  ::close(fd_);
  fd_ = -1;
}

}  // namespace pealab::stages::udp

#pragma once
// Small POSIX UDP helpers shared by the link (UdpStageIo) and its emulator (PlantEmulator):
// "HOST:PORT" parsing, a monotonic clock in ns, and waiting on one socket until a deadline.
#include <sys/socket.h>

#include <cstdint>
#include <string>

#include "realtime/monotonic_clock.hpp"

namespace pealab::hil {

/// A resolved socket address (IPv4 or IPv6).
struct SocketAddress {
  sockaddr_storage storage{};
  socklen_t length = 0;
  int family = 0;
};

/// Resolves "HOST:PORT" ("[v6]:PORT" for IPv6); port 0 is allowed when `allow_port_zero` (bind
/// an ephemeral port). Throws std::invalid_argument naming `what` and the address.
SocketAddress resolve_address(const std::string& address, const std::string& what, bool allow_port_zero = false);

/// "HOST:PORT" of a socket address (numeric).
std::string to_string(const SocketAddress& a);

/// CLOCK_MONOTONIC in nanoseconds: the real-time clock (realtime/monotonic_clock.hpp), the one
/// both ends of the link and the loop read.
using realtime::monotonic_ns;

/// Waits until `fd` is readable or CLOCK_MONOTONIC reaches `until_ns` (ppoll: ns resolution).
/// Returns true when readable. Never allocates.
bool wait_readable(int fd, std::int64_t until_ns) noexcept;

}  // namespace pealab::hil

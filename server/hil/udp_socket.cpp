#include "hil/udp_socket.hpp"

#include <arpa/inet.h>
#include <netdb.h>
#include <poll.h>
#include <time.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace pealab::hil {

SocketAddress resolve_address(const std::string& address, const std::string& what, bool allow_port_zero) {
  auto bad = [&](const std::string& why) {
    return std::invalid_argument(what + ": '" + address + "' " + why + " (expected HOST:PORT, e.g. 127.0.0.1:9750)");
  };
  std::string host, port;
  if (!address.empty() && address.front() == '[') {
    const auto close = address.find(']');
    if (close == std::string::npos || close + 1 >= address.size() || address[close + 1] != ':')
      throw bad("is not [IPv6]:PORT");
    host = address.substr(1, close - 1);
    port = address.substr(close + 2);
  } else {
    const auto colon = address.rfind(':');
    if (colon == std::string::npos || colon == 0) throw bad("has no host or port");
    host = address.substr(0, colon);
    port = address.substr(colon + 1);
  }
  if (port.empty() || port.size() > 5 || port.find_first_not_of("0123456789") != std::string::npos)
    throw bad("has no numeric port");
  const long p = std::stol(port);
  if (p > 65535 || (p == 0 && !allow_port_zero)) throw bad("has a port outside 1..65535");
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_DGRAM;
  hints.ai_flags = AI_NUMERICSERV;
  addrinfo* res = nullptr;
  if (const int rc = getaddrinfo(host.c_str(), port.c_str(), &hints, &res); rc != 0 || res == nullptr)
    throw bad(std::string("does not resolve: ") + gai_strerror(rc));
  SocketAddress out;
  std::memcpy(&out.storage, res->ai_addr, res->ai_addrlen);
  out.length = static_cast<socklen_t>(res->ai_addrlen);
  out.family = res->ai_family;
  freeaddrinfo(res);
  return out;
}

std::string to_string(const SocketAddress& a) {
  char host[INET6_ADDRSTRLEN] = {};
  if (a.family == AF_INET) {
    const auto* s = reinterpret_cast<const sockaddr_in*>(&a.storage);
    inet_ntop(AF_INET, &s->sin_addr, host, sizeof(host));
    return std::string(host) + ":" + std::to_string(ntohs(s->sin_port));
  }
  const auto* s = reinterpret_cast<const sockaddr_in6*>(&a.storage);
  inet_ntop(AF_INET6, &s->sin6_addr, host, sizeof(host));
  return "[" + std::string(host) + "]:" + std::to_string(ntohs(s->sin6_port));
}

bool wait_readable(int fd, std::int64_t until_ns) noexcept {
  for (;;) {
    const std::int64_t left = until_ns - monotonic_ns();
    if (left <= 0) return false;
    pollfd p{fd, POLLIN, 0};
    timespec ts{static_cast<time_t>(left / 1'000'000'000), static_cast<long>(left % 1'000'000'000)};
    const int rc = ppoll(&p, 1, &ts, nullptr);
    if (rc > 0) return true;
    if (rc == 0) return false;
    if (errno != EINTR) return false;
  }
}

}  // namespace pealab::hil

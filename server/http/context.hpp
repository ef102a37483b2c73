#pragma once
// What every session of one server shares: the service (the application behind the sockets),
// the limits, the connection counts (total and per client address), the work pools, the
// WebSocket byte budget, the log.
#include <boost/asio/ip/address.hpp>
#include <spdlog/logger.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <map>
#include <memory>
#include <mutex>

#include "http/ws_budget.hpp"

namespace pealab::http {

class Service;
class WorkPool;

struct SessionLimits {
  std::size_t max_body = 1 << 20;             ///< bytes of a request body (413 beyond)
  std::size_t max_header = 16 << 10;          ///< bytes of a request header
  std::size_t max_connections = 256;          ///< open HTTP + WebSocket connections (503 beyond)
  std::size_t max_connections_per_ip = 32;    ///< of them from one client address (503 beyond)
  std::chrono::seconds read_timeout{30};      ///< a whole request header, a body, an idle keep-alive
  /// A request header (or the first byte of the next keep-alive request) must make progress at
  /// least this often: a slowloris client trickling bytes keeps a slot for this long, not 30 s.
  std::chrono::milliseconds header_progress_timeout{5000};
  std::chrono::seconds write_timeout{30};
  /// Bytes of answers being written, all connections together: while more are held (for
  /// clients that read slowly or not at all), a request of the large-answer lane gets 503 +
  /// Retry-After, so slow readers cannot make the server hold answer after answer.
  std::size_t answer_budget_bytes = std::size_t{512} << 20;
  std::size_t ws_queue_frames = 8;            ///< trace frames queued per viewer before old ones drop
  std::chrono::milliseconds frame_period{33}; ///< ~30 frames per second
  std::size_t ws_max_frame_rows = 20000;      ///< rows in one frame at most
  /// Serialized bytes one frame aims at (rows = this / (channels x ~20 B)): a late viewer
  /// catches up in many small frames, sent as its socket drains.
  std::size_t ws_frame_bytes = 128 << 10;
  std::size_t ws_budget_bytes = 64 << 20;     ///< serialized WebSocket messages held, all viewers together
  std::size_t ws_max_texts = 64;              ///< control messages (status, events) queued per viewer
  int ws_send_buffer = 512 << 10;             ///< SO_SNDBUF of a viewer's socket: bounded kernel buffering
};

struct ServerContext {
  ServerContext(const Service& s, SessionLimits l, std::shared_ptr<spdlog::logger> lg)
      : service(s), limits(l), log(std::move(lg)), ws_budget(l.ws_budget_bytes, std::chrono::milliseconds(500)) {}
  const Service& service;
  SessionLimits limits;
  std::shared_ptr<spdlog::logger> log;
  std::atomic<std::size_t> connections{0};
  std::atomic<std::size_t> answer_bytes{0};  ///< bodies being written now (limits.answer_budget_bytes)
  WorkPool* light = nullptr;  ///< database work of one request (null: run inline)
  WorkPool* heavy = nullptr;  ///< traces, comparisons, stored WebSocket replays (null: inline)
  WorkPool* frames = nullptr; ///< live WebSocket frames, serialised off the network threads (null: inline)
  WsBudget ws_budget;

  /// Counts a connection from `ip` against both limits; false (nothing counted) when over one,
  /// with `per_ip` telling which.
  bool try_connect(const boost::asio::ip::address& ip, bool& per_ip_limit) {
    std::lock_guard lock(ip_mutex_);
    per_ip_limit = false;
    if (connections.load() >= limits.max_connections) return false;
    auto& n = per_ip_[ip];
    if (n >= limits.max_connections_per_ip) {
      if (n == 0) per_ip_.erase(ip);
      per_ip_limit = true;
      return false;
    }
    ++n;
    connections.fetch_add(1);
    return true;
  }
  void disconnect(const boost::asio::ip::address& ip) {
    std::lock_guard lock(ip_mutex_);
    auto it = per_ip_.find(ip);
    if (it != per_ip_.end() && --it->second == 0) per_ip_.erase(it);
    connections.fetch_sub(1);
  }

 private:
  std::mutex ip_mutex_;
  std::map<boost::asio::ip::address, std::size_t> per_ip_;
};

/// One counted connection; released when the session that holds it ends.
class ConnectionSlot {
 public:
  ConnectionSlot() = default;
  ConnectionSlot(std::shared_ptr<ServerContext> ctx, boost::asio::ip::address ip) : ctx_(std::move(ctx)), ip_(ip) {}
  ConnectionSlot(ConnectionSlot&& o) noexcept : ctx_(std::move(o.ctx_)), ip_(o.ip_) {}
  ConnectionSlot& operator=(ConnectionSlot&& o) noexcept {
    release();
    ctx_ = std::move(o.ctx_);
    ip_ = o.ip_;
    return *this;
  }
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  ~ConnectionSlot() { release(); }

 private:
  void release() {
    if (ctx_) ctx_->disconnect(ip_);
    ctx_.reset();
  }
  std::shared_ptr<ServerContext> ctx_;
  boost::asio::ip::address ip_;
};

}  // namespace pealab::http

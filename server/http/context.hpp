#pragma once
// What every session of one server shares: the API, the limits, the connection count, the log.
#include <spdlog/logger.h>

#include <atomic>
#include <chrono>
#include <cstddef>
#include <memory>

namespace pealab::api {
class Api;
}

namespace pealab::http {

struct SessionLimits {
  std::size_t max_body = 1 << 20;             ///< bytes of a request body (413 beyond)
  std::size_t max_header = 16 << 10;          ///< bytes of a request header
  std::size_t max_connections = 256;          ///< open HTTP + WebSocket connections (503 beyond)
  std::chrono::seconds read_timeout{30};      ///< idle keep-alive / slow request
  std::chrono::seconds write_timeout{30};
  std::size_t ws_queue_frames = 8;            ///< trace frames queued per viewer before old ones drop
  std::chrono::milliseconds frame_period{33}; ///< ~30 frames per second
  std::size_t ws_max_frame_rows = 20000;      ///< rows in one frame (a late viewer catches up in steps)
  int ws_send_buffer = 512 << 10;             ///< SO_SNDBUF of a viewer's socket: bounded kernel buffering
};

struct ServerContext {
  ServerContext(const api::Api& a, SessionLimits l, std::shared_ptr<spdlog::logger> lg)
      : api(a), limits(l), log(std::move(lg)) {}
  const api::Api& api;
  SessionLimits limits;
  std::shared_ptr<spdlog::logger> log;
  std::atomic<std::size_t> connections{0};
};

/// One counted connection; released when the session that holds it ends.
class ConnectionSlot {
 public:
  ConnectionSlot() = default;
  explicit ConnectionSlot(std::shared_ptr<ServerContext> ctx) : ctx_(std::move(ctx)) {}
  ConnectionSlot(ConnectionSlot&& o) noexcept : ctx_(std::move(o.ctx_)) {}
  ConnectionSlot& operator=(ConnectionSlot&& o) noexcept {
    release();
    ctx_ = std::move(o.ctx_);
    return *this;
  }
  ConnectionSlot(const ConnectionSlot&) = delete;
  ConnectionSlot& operator=(const ConnectionSlot&) = delete;
  ~ConnectionSlot() { release(); }

 private:
  void release() {
    if (ctx_) ctx_->connections.fetch_sub(1);
    ctx_.reset();
  }
  std::shared_ptr<ServerContext> ctx_;
};

}  // namespace pealab::http

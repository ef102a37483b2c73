#include "http/listener.hpp"

#include <boost/asio/strand.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core/bind_handler.hpp>

#include "http/fail.hpp"
#include "http/http_session.hpp"

namespace pealab::http {

namespace net = boost::asio;
using tcp = net::ip::tcp;

Listener::Listener(net::io_context& ioc, const tcp::endpoint& endpoint, std::shared_ptr<ServerContext> ctx)
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), ctx_(std::move(ctx)), backoff_(acceptor_.get_executor()) {
  acceptor_.open(endpoint.protocol());
  acceptor_.set_option(net::socket_base::reuse_address(true));
  acceptor_.bind(endpoint);
  acceptor_.listen(net::socket_base::max_listen_connections);
  endpoint_ = acceptor_.local_endpoint();
}

void Listener::run() { do_accept(); }

void Listener::stop() {
  net::post(acceptor_.get_executor(), [self = shared_from_this()] {
    boost::system::error_code ec;
    self->acceptor_.close(ec);
    self->backoff_.cancel();
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), boost::beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
}

namespace {
// At most one line a second for a repeating condition; `unlogged` counts the lines skipped.
bool log_now(std::chrono::steady_clock::time_point& last, std::uint64_t& unlogged) {
  const auto now = std::chrono::steady_clock::now();
  if (now - last < std::chrono::seconds(1)) {
    ++unlogged;
    return false;
  }
  last = now;
  return true;
}
}  // namespace

void Listener::refuse(tcp::socket socket, const char* why) {
  // Over a limit: a short 503 and close, without reading the request.
  static const std::string kBusy =
      "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: close\r\n"
      "Retry-After: 1\r\nContent-Length: 50\r\n\r\n{\"error\": \"too many connections; try again later\"}";
  auto s = std::make_shared<tcp::socket>(std::move(socket));
  net::async_write(*s, net::buffer(kBusy), [s](boost::beast::error_code, std::size_t) {
    boost::beast::error_code ignored;
    s->shutdown(tcp::socket::shutdown_send, ignored);
  });
  if (log_now(last_refusal_log_, refusals_unlogged_)) {
    ctx_->log->warn("http refused={} limit={} per_ip_limit={} not_logged={}", why, ctx_->limits.max_connections,
                    ctx_->limits.max_connections_per_ip, refusals_unlogged_);
    refusals_unlogged_ = 0;
  }
}

void Listener::on_accept(boost::beast::error_code ec, tcp::socket socket) {
  if (ec) {
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
    // EMFILE/ENFILE/ENOBUFS...: the pending connection stays in the backlog and accept() would
    // fail again at once. Wait, then retry (connections that close meanwhile free descriptors).
    if (log_now(last_error_log_, errors_unlogged_)) {
      ctx_->log->warn("net what=accept error=\"{}\" backoff_ms=100 not_logged={}", ec.message(), errors_unlogged_);
      errors_unlogged_ = 0;
    }
    backoff_.expires_after(std::chrono::milliseconds(100));
    backoff_.async_wait([self = shared_from_this()](boost::beast::error_code tec) {
      if (!tec && self->acceptor_.is_open()) self->do_accept();
    });
    return;
  }
  boost::beast::error_code rec;
  const auto remote = socket.remote_endpoint(rec);
  bool per_ip = false;
  if (rec) {
    // The peer is already gone: nothing to serve.
  } else if (!ctx_->try_connect(remote.address(), per_ip)) {
    refuse(std::move(socket), per_ip ? "per-ip-limit" : "connection-limit");
  } else {
    std::make_shared<HttpSession>(std::move(socket), ctx_, ConnectionSlot(ctx_, remote.address()))->run();
  }
  if (acceptor_.is_open()) do_accept();
}

}  // namespace pealab::http

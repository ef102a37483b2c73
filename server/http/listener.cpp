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
    : ioc_(ioc), acceptor_(net::make_strand(ioc)), ctx_(std::move(ctx)) {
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
  });
}

void Listener::do_accept() {
  acceptor_.async_accept(net::make_strand(ioc_), boost::beast::bind_front_handler(&Listener::on_accept, shared_from_this()));
}

void Listener::on_accept(boost::beast::error_code ec, tcp::socket socket) {
  if (ec) {
    fail(*ctx_->log, ec, "accept");
    if (ec == net::error::operation_aborted || !acceptor_.is_open()) return;
  } else if (ctx_->connections.fetch_add(1) >= ctx_->limits.max_connections) {
    ctx_->connections.fetch_sub(1);
    // Over the limit: a short 503 and close, without reading the request.
    static const std::string kBusy =
        "HTTP/1.1 503 Service Unavailable\r\nContent-Type: application/json\r\nConnection: close\r\n"
        "Retry-After: 1\r\nContent-Length: 50\r\n\r\n{\"error\": \"too many connections; try again later\"}";
    auto s = std::make_shared<tcp::socket>(std::move(socket));
    net::async_write(*s, net::buffer(kBusy), [s](boost::beast::error_code, std::size_t) {
      boost::beast::error_code ignored;
      s->shutdown(tcp::socket::shutdown_send, ignored);
    });
    ctx_->log->warn("http refused=connection-limit limit={}", ctx_->limits.max_connections);
  } else {
    std::make_shared<HttpSession>(std::move(socket), ctx_, ConnectionSlot(ctx_))->run();
  }
  if (acceptor_.is_open()) do_accept();
}

}  // namespace pealab::http

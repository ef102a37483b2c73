#pragma once
// Accepts TCP connections and hands each to an HttpSession on its own strand; beyond the
// connection limit it answers 503 and closes.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core/error.hpp>
#include <memory>

#include "http/context.hpp"

namespace pealab::http {

class Listener : public std::enable_shared_from_this<Listener> {
 public:
  /// Opens, binds and listens (throws boost::system::system_error when it cannot).
  Listener(boost::asio::io_context& ioc, const boost::asio::ip::tcp::endpoint& endpoint,
           std::shared_ptr<ServerContext> ctx);
  void run();
  /// Stops accepting (posted to the acceptor's strand).
  void stop();
  boost::asio::ip::tcp::endpoint local_endpoint() const { return endpoint_; }

 private:
  void do_accept();
  void on_accept(boost::beast::error_code ec, boost::asio::ip::tcp::socket socket);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::shared_ptr<ServerContext> ctx_;
  boost::asio::ip::tcp::endpoint endpoint_;
};

}  // namespace pealab::http

#pragma once
// Accepts TCP connections and hands each to an HttpSession on its own strand; beyond the
// connection limits (total, per client address) it answers 503 and closes. When accept()
// fails (EMFILE: out of file descriptors) it waits a little before the next try instead of
// spinning, and logs such errors at most once a second, with how many it did not log.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <chrono>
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
  void refuse(boost::asio::ip::tcp::socket socket, const char* why);

  boost::asio::io_context& ioc_;
  boost::asio::ip::tcp::acceptor acceptor_;
  std::shared_ptr<ServerContext> ctx_;
  boost::asio::ip::tcp::endpoint endpoint_;
  boost::asio::steady_timer backoff_;
  std::chrono::steady_clock::time_point last_error_log_{};
  std::uint64_t errors_unlogged_ = 0;
  std::chrono::steady_clock::time_point last_refusal_log_{};
  std::uint64_t refusals_unlogged_ = 0;
};

}  // namespace pealab::http

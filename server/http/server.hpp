#pragma once
// The network side of `pealab serve`: an io_context run by a few threads, one Listener, and the
// sessions it spawns. Start, then stop from any thread.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "http/context.hpp"

namespace pealab::http {

class Listener;

class Server {
 public:
  Server(const api::Api& api, SessionLimits limits, std::shared_ptr<spdlog::logger> log, int threads);
  ~Server();

  /// Binds and listens (throws on failure); returns the bound endpoint (port 0 picks one).
  boost::asio::ip::tcp::endpoint listen(const std::string& address, unsigned short port);
  /// Starts the threads (returns at once).
  void start();
  /// Stops accepting new connections; open ones go on.
  void stop_accepting();
  /// Stops everything and joins the threads.
  void stop();
  boost::asio::io_context& io() noexcept { return ioc_; }

 private:
  boost::asio::io_context ioc_;
  std::shared_ptr<ServerContext> ctx_;
  std::shared_ptr<Listener> listener_;
  int threads_;
  std::vector<std::thread> pool_;
};

}  // namespace pealab::http

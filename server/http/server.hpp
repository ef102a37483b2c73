#pragma once
// The network side of `pealab serve`: an io_context run by a few threads, one Listener, the
// sessions it spawns, the two work pools their handlers run on (small database work; large
// answers) and the pool that serialises live WebSocket frames. Start, then stop from any thread.
#include <boost/asio/io_context.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "http/context.hpp"

namespace pealab::http {

class Listener;
class Service;
class WorkPool;

/// Threads and queue bounds of the work pools (a full pool answers 503 + Retry-After).
struct PoolSizes {
  int light_threads = 4;           ///< database work of one request: POST, PATCH, DELETE, GET of runs
  std::size_t light_queue = 64;    ///< its jobs queued or running
  int heavy_threads = 2;           ///< traces, comparisons, stored WebSocket replays
  std::size_t heavy_queue = 16;
  /// Live WebSocket frames are serialised here, never on a network thread. A viewer has at most
  /// one frame being built, so the queue holds at most one job per connection (its bound).
  int frame_threads = 2;
};

/// True on one of a Server's network (io_context) threads: where nothing blocking or
/// CPU-heavy may run (tests check that frames are built elsewhere).
bool on_network_thread() noexcept;

class Server {
 public:
  Server(const Service& service, SessionLimits limits, std::shared_ptr<spdlog::logger> log, int threads,
         PoolSizes pools = {});
  ~Server();

  /// Binds and listens (throws on failure); returns the bound endpoint (port 0 picks one).
  boost::asio::ip::tcp::endpoint listen(const std::string& address, unsigned short port);
  /// Starts the threads (returns at once).
  void start();
  /// Stops accepting new connections; open ones go on.
  void stop_accepting();
  /// Stops everything and joins the threads (the pools finish their queued jobs first).
  void stop();
  boost::asio::io_context& io() noexcept { return ioc_; }

 private:
  boost::asio::io_context ioc_;
  std::shared_ptr<ServerContext> ctx_;
  std::unique_ptr<WorkPool> light_, heavy_, frames_;
  std::shared_ptr<Listener> listener_;
  int threads_;
  std::vector<std::thread> pool_;
};

}  // namespace pealab::http

#include "http/server.hpp"

#include <boost/asio/ip/address.hpp>
#include <pthread.h>

#include "http/listener.hpp"
#include "http/work_pool.hpp"

namespace pealab::http {

namespace {
thread_local bool network_thread = false;
}

bool on_network_thread() noexcept { return network_thread; }

Server::Server(const Service& service, SessionLimits limits, std::shared_ptr<spdlog::logger> log, int threads,
               PoolSizes pools)
    : ioc_(std::max(1, threads)),
      ctx_(std::make_shared<ServerContext>(service, limits, std::move(log))),
      light_(std::make_unique<WorkPool>("database", pools.light_threads, pools.light_queue)),
      // Large answers are CPU work: a lower priority keeps the network threads answering.
      heavy_(std::make_unique<WorkPool>("large-answer", pools.heavy_threads, pools.heavy_queue, 5)),
      frames_(std::make_unique<WorkPool>("ws-frames", pools.frame_threads, limits.max_connections)),
      threads_(std::max(1, threads)) {
  ctx_->light = light_.get();
  ctx_->heavy = heavy_.get();
  ctx_->frames = frames_.get();
}

Server::~Server() { stop(); }

boost::asio::ip::tcp::endpoint Server::listen(const std::string& address, unsigned short port) {
  const auto addr = boost::asio::ip::make_address(address);
  listener_ = std::make_shared<Listener>(ioc_, boost::asio::ip::tcp::endpoint(addr, port), ctx_);
  listener_->run();
  return listener_->local_endpoint();
}

void Server::start() {
  for (int i = 0; i < threads_; ++i)
    pool_.emplace_back([this] {
      network_thread = true;
      pthread_setname_np(pthread_self(), "http-io");
      ioc_.run();
    });
}

void Server::stop_accepting() {
  if (listener_) listener_->stop();
}

void Server::stop() {
  light_->join();
  heavy_->join();
  frames_->join();
  ioc_.stop();
  for (auto& t : pool_)
    if (t.joinable() && t.get_id() != std::this_thread::get_id()) t.join();
  pool_.clear();
}

}  // namespace pealab::http

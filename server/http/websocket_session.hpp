#pragma once
// One viewer of one run over WebSocket (API.md "WebSocket"). A timer on the session's strand
// (~30 Hz) looks at what the run's worker has published and queues a frame with every sample
// since the last one; the worker never knows the viewer exists. Frames are queued as small
// descriptors and serialised only when written; the queue is bounded: when a viewer is slower
// than the run, its oldest queued frame is dropped and counted (the next frame starts later: a
// gap, never reordering). Status, event, ack and final messages are never dropped. A finished
// run is replayed from the database, one frame at a time as the viewer takes them.
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <deque>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "http/context.hpp"
#include "runs/live_run.hpp"

namespace pealab::http {

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession> {
 public:
  WebSocketSession(boost::asio::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx, ConnectionSlot slot,
                   std::int64_t run_id, std::map<std::string, std::string> query);
  ~WebSocketSession();
  /// Accepts the upgrade request and starts streaming.
  void run(boost::beast::http::request<boost::beast::http::string_body> req);

 private:
  struct Out {
    bool frame = false;  // a live frame descriptor (droppable), else a ready text message
    std::string text;
    std::int64_t from = 0, n = 0;
  };

  void on_accept(boost::beast::error_code ec);
  void start();
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void arm_timer();
  void on_tick(boost::beast::error_code ec);
  void pump(bool tick);
  void pump_stored();
  void enqueue_text(std::string text);
  void enqueue_frame(std::int64_t from, std::int64_t n);
  std::string build_live_frame(const Out& o);
  void do_write();
  void on_write(boost::beast::error_code ec, std::size_t bytes);
  void send_final(const std::string& status, nlohmann::json metrics, nlohmann::json error, nlohmann::json timing);
  void do_close();

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::asio::steady_timer timer_;
  boost::beast::flat_buffer in_;
  std::shared_ptr<ServerContext> ctx_;
  ConnectionSlot slot_;
  const std::int64_t run_id_;
  std::map<std::string, std::string> query_;
  std::size_t max_points_ = 0;
  std::vector<std::string> names_;  // channels sent, "t" first

  std::shared_ptr<runs::LiveRun> live_;  // null: replay of a stored run
  std::int64_t stored_rows_ = 0;
  std::int64_t cursor_ = 0;  // next sample to send
  std::size_t events_seen_ = 0;
  std::string last_status_;
  unsigned ticks_ = 0;

  std::deque<Out> queue_;
  std::size_t frames_queued_ = 0;
  std::string writing_;
  bool busy_ = false, final_queued_ = false, closing_ = false, closed_ = false;
  std::int64_t seq_ = 0, dropped_ = 0, frames_sent_ = 0, bytes_sent_ = 0;
  std::chrono::steady_clock::time_point opened_;
};

}  // namespace pealab::http

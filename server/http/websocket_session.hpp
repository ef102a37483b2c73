#pragma once
// One WebSocket viewer: the socket, its outgoing queue and the bounds on it; what is said is the
// Stream's (the application side, e.g. api/streams/run_stream). A timer on the session's strand
// (~30 Hz) asks the stream what is new. Frames are queued as small descriptors and serialised
// only when their turn to be written comes, on the frame pool (never on a network thread), so a
// late viewer catches up in many small frames as its socket drains. Memory is bounded three
// ways: the frame queue per viewer (the oldest frame drops when a viewer is slower than the
// data), control messages per viewer (status coalesces, old events drop), and one byte budget
// for what all viewers hold (WsBudget: a frame that would pass it is dropped, and the viewer
// holding bytes the longest is closed). Every loss is counted for the stream to tell
// (`dropped`, `events_dropped`). Blocking work the stream asks for runs on the server's pools.
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <deque>
#include <memory>
#include <string>

#include "http/context.hpp"
#include "http/stream.hpp"

namespace pealab::http {

class WebSocketSession : public std::enable_shared_from_this<WebSocketSession>, private StreamSink {
 public:
  WebSocketSession(boost::asio::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx, ConnectionSlot slot,
                   std::unique_ptr<Stream> stream);
  ~WebSocketSession() override;
  /// Accepts the upgrade request and starts the stream.
  void run(boost::beast::http::request<boost::beast::http::string_body> req);

 private:
  struct Out {
    MessageKind kind = MessageKind::kMessage;
    std::string text;
    FrameBuilder build;         // a frame to build (kFrame)
    std::size_t estimate = 0;   // its bytes, for the budget
    bool is_frame_text = false; // a frame already serialised
  };

  // StreamSink
  void send(std::string text, MessageKind kind) override;
  void send_frame_text(std::string text) override;
  void send_frame(FrameBuilder build, std::size_t estimate) override;
  void fail(unsigned status, const std::string& message) override;
  void finish() override;
  void start_ticks() override;
  bool offload(Lane lane, std::function<void()> work, std::function<void()> done) override;
  std::function<void(std::function<void()>)> poster() override;
  bool hold(std::size_t bytes) override;
  void release(std::size_t bytes) override;
  std::int64_t next_seq() override { return seq_++; }
  std::int64_t dropped() const override { return dropped_; }
  std::int64_t events_dropped() const override { return events_dropped_; }
  std::size_t frames_queued() const override { return frames_queued_; }
  bool idle() const override { return !busy_ && queue_.empty(); }
  const SessionLimits& limits() const override { return ctx_->limits; }

  void on_accept(boost::beast::error_code ec);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void arm_timer();
  void on_tick(boost::beast::error_code ec);
  void enqueue(Out o);
  void do_write();
  void write_built(std::string text, std::size_t estimate);
  void start_write();
  void on_write(boost::beast::error_code ec, std::size_t bytes);
  void maybe_close();
  void evict();
  void do_close();

  boost::beast::websocket::stream<boost::beast::tcp_stream> ws_;
  boost::asio::steady_timer timer_;
  boost::beast::flat_buffer in_;
  std::shared_ptr<ServerContext> ctx_;
  ConnectionSlot slot_;
  std::unique_ptr<Stream> stream_;
  std::string label_;

  std::deque<Out> queue_;
  std::size_t frames_queued_ = 0, texts_queued_ = 0;
  std::string writing_;
  std::size_t held_ = 0;         // bytes of writing_ accounted in the budget
  std::size_t stream_held_ = 0;  // bytes the stream holds (hold/release)
  WsBudget::Id budget_id_ = 0;
  int offloads_ = 0;             // offloaded jobs whose completion has not run yet
  bool busy_ = false, ticking_ = false, finishing_ = false, closed_ = false, evicted_ = false;
  std::int64_t seq_ = 0, dropped_ = 0, events_dropped_ = 0, frames_sent_ = 0, bytes_sent_ = 0;
  std::chrono::steady_clock::time_point opened_;
};

}  // namespace pealab::http

#pragma once
// One viewer of one run over WebSocket (api.md "WebSocket"). A timer on the session's strand
// (~30 Hz) looks at what the run's worker has published and queues a frame with the samples
// since the last one; the worker never knows the viewer exists. Frames are queued as small
// descriptors and serialised only when written, in frames of about `ws_frame_bytes`, so a late
// viewer catches up in many small frames as its socket drains. Memory is bounded three ways:
// the frame queue per viewer (the oldest frame drops when a viewer is slower than the run),
// control messages per viewer (status coalesces, old events drop), and one byte budget for
// what all viewers hold (WsBudget: a frame that would pass it is dropped, and the viewer
// holding bytes the longest is closed). Every loss is told: `dropped` in frames, status and
// final messages, the step gap between frames, `events_dropped`. Database work (the first
// lookup, stored replays) runs on the server's pools, never on the network thread; a replay
// with `max_points` reads the whole run and is a large answer (Api::admit_answer).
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

#include "api/trace_table.hpp"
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
  enum class Kind { kFrame, kMessage, kStatus, kEvent };  // kFrame: a live descriptor (droppable)
  struct Out {
    Kind kind = Kind::kMessage;
    std::string text;
    std::int64_t from = 0, n = 0;
    bool is_frame_text = false;  // a stored frame, already serialized
  };
  /// What the first lookup (on the pool) found.
  struct Start {
    std::shared_ptr<runs::LiveRun> live;
    std::vector<std::string> names;
    std::string hello;
    std::int64_t stored_rows = 0;
    std::string last_status;
  };

  void on_accept(boost::beast::error_code ec);
  Start lookup() const;
  void started(Start s);
  void do_read();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void arm_timer();
  void on_tick(boost::beast::error_code ec);
  void pump(bool tick);
  void pump_stored();
  void replay_slice();
  void fail_stream(unsigned status, const std::string& message);
  void enqueue_text(std::string text, Kind kind = Kind::kMessage, bool is_frame_text = false);
  void enqueue_frame(std::int64_t from, std::int64_t n);
  std::string build_live_frame(const Out& o);
  std::size_t estimate_bytes(std::int64_t rows) const;
  void do_write();
  void on_write(boost::beast::error_code ec, std::size_t bytes);
  void send_final(const std::string& status, nlohmann::json metrics, nlohmann::json error, nlohmann::json timing);
  void evict();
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
  std::int64_t rows_per_frame_ = 1;

  std::shared_ptr<runs::LiveRun> live_;  // null: replay of a stored run
  std::int64_t stored_rows_ = 0;
  std::int64_t cursor_ = 0;  // next sample to send
  std::size_t events_seen_ = 0;
  std::string last_status_;
  unsigned ticks_ = 0;
  bool started_ = false, building_ = false;
  // A decimated stored replay (max_points): the kept rows and their original indices.
  std::optional<api::TraceTable> replay_;
  std::vector<std::size_t> replay_rows_;
  std::size_t replay_pos_ = 0, replay_held_ = 0;

  std::deque<Out> queue_;
  std::size_t frames_queued_ = 0, texts_queued_ = 0;
  std::string writing_;
  std::size_t held_ = 0;  // bytes of writing_ accounted in the budget
  WsBudget::Id budget_id_ = 0;
  bool busy_ = false, final_queued_ = false, closing_ = false, closed_ = false, evicted_ = false;
  std::int64_t seq_ = 0, dropped_ = 0, events_dropped_ = 0, frames_sent_ = 0, bytes_sent_ = 0;
  std::chrono::steady_clock::time_point opened_;
};

}  // namespace pealab::http

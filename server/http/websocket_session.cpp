#include "http/websocket_session.hpp"

#include <boost/asio/post.hpp>

#include <algorithm>
#include <nlohmann/json.hpp>

#include "http/fail.hpp"
#include "http/work_pool.hpp"

namespace pealab::http {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;

WebSocketSession::WebSocketSession(net::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx,
                                   ConnectionSlot slot, std::unique_ptr<Stream> stream)
    : ws_(std::move(socket)),
      timer_(ws_.get_executor()),
      ctx_(std::move(ctx)),
      slot_(std::move(slot)),
      stream_(std::move(stream)),
      label_(stream_->describe()) {}

WebSocketSession::~WebSocketSession() {
  stream_.reset();  // before the budget entry it may still hold bytes in
  if (budget_id_) ctx_->ws_budget.leave(budget_id_);
  ctx_->log->info("ws {} frames={} dropped={} events_dropped={} bytes={} s={:.1f}{}", label_, frames_sent_, dropped_,
                  events_dropped_, bytes_sent_,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - opened_).count(),
                  evicted_ ? " closed=over-memory-budget" : "");
}

void WebSocketSession::run(beast::http::request<beast::http::string_body> req) {
  opened_ = std::chrono::steady_clock::now();
  beast::get_lowest_layer(ws_).expires_never();  // the websocket stream has its own timeouts
  // A fixed kernel send buffer (no autotuning to megabytes): a viewer that does not read fills
  // it quickly, and from then on our bounded queue drops its old frames.
  boost::system::error_code ignored;
  beast::get_lowest_layer(ws_).socket().set_option(net::socket_base::send_buffer_size(ctx_->limits.ws_send_buffer), ignored);
  ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
  ws_.set_option(websocket::stream_base::decorator(
      [](websocket::response_type& res) { res.set(beast::http::field::server, "pealab/" PEALAB_VERSION); }));
  ws_.read_message_max(64 * 1024);
  ws_.async_accept(req, beast::bind_front_handler(&WebSocketSession::on_accept, shared_from_this()));
}

void WebSocketSession::on_accept(beast::error_code ec) {
  if (ec) return http::fail(*ctx_->log, ec, "ws accept");
  std::weak_ptr<WebSocketSession> weak = shared_from_this();
  budget_id_ = ctx_->ws_budget.join([weak] {
    if (auto self = weak.lock()) net::post(self->ws_.get_executor(), [self] { self->evict(); });
  });
  do_read();
  stream_->start(*this);
}

// ---- StreamSink ---------------------------------------------------------------------------------

void WebSocketSession::send(std::string text, MessageKind kind) {
  Out o;
  o.kind = kind;
  o.text = std::move(text);
  enqueue(std::move(o));
}

void WebSocketSession::send_frame_text(std::string text) {
  Out o;
  o.text = std::move(text);
  o.is_frame_text = true;
  enqueue(std::move(o));
}

void WebSocketSession::send_frame(FrameBuilder build, std::size_t estimate) {
  Out o;
  o.kind = MessageKind::kFrame;
  o.build = std::move(build);
  o.estimate = estimate;
  enqueue(std::move(o));
}

void WebSocketSession::fail(unsigned status, const std::string& message) {
  send(nlohmann::json{{"type", "error"}, {"status", status}, {"error", message}}.dump(), MessageKind::kMessage);
  finish();
}

void WebSocketSession::finish() {
  finishing_ = true;
  ticking_ = false;
  timer_.cancel();
  maybe_close();
}

void WebSocketSession::start_ticks() {
  if (ticking_ || finishing_ || closed_) return;
  ticking_ = true;
  arm_timer();
}

bool WebSocketSession::offload(Lane lane, std::function<void()> work, std::function<void()> done) {
  WorkPool* pool = lane == Lane::kHeavy ? ctx_->heavy : lane == Lane::kLight ? ctx_->light : nullptr;
  ++offloads_;
  auto job = [self = shared_from_this(), work = std::move(work), done = std::move(done)]() mutable {
    work();
    net::post(self->ws_.get_executor(), [self, done = std::move(done)] {
      --self->offloads_;
      if (!self->closed_) done();
      self->maybe_close();
    });
  };
  if (!pool) {
    job();
    return true;
  }
  if (pool->post(std::move(job))) return true;
  --offloads_;
  return false;
}

std::function<void(std::function<void()>)> WebSocketSession::poster() {
  return [self = shared_from_this()](std::function<void()> f) {
    net::post(self->ws_.get_executor(), [self, f = std::move(f)] {
      if (!self->closed_) f();
    });
  };
}

bool WebSocketSession::hold(std::size_t bytes) {
  if (!ctx_->ws_budget.acquire(budget_id_, bytes, false)) return false;
  stream_held_ += bytes;
  return true;
}

void WebSocketSession::release(std::size_t bytes) {
  bytes = std::min(bytes, stream_held_);
  stream_held_ -= bytes;
  ctx_->ws_budget.release(budget_id_, bytes);
}

// ---- reading ------------------------------------------------------------------------------------

void WebSocketSession::do_read() {
  ws_.async_read(in_, beast::bind_front_handler(&WebSocketSession::on_read, shared_from_this()));
}

void WebSocketSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    closed_ = true;
    timer_.cancel();
    return http::fail(*ctx_->log, ec, "ws read");
  }
  const std::string text = beast::buffers_to_string(in_.data());
  in_.consume(in_.size());
  try {
    stream_->on_message(text);
  } catch (const std::exception& e) {  // the stream answers its own errors; never end the I/O thread
    fail(500, std::string("cannot stream: ") + e.what());
  }
  do_read();
}

// ---- ticks --------------------------------------------------------------------------------------

void WebSocketSession::arm_timer() {
  timer_.expires_after(ctx_->limits.frame_period);
  timer_.async_wait(beast::bind_front_handler(&WebSocketSession::on_tick, shared_from_this()));
}

void WebSocketSession::on_tick(beast::error_code ec) {
  if (ec || closed_ || finishing_ || !ticking_) return;
  try {
    stream_->on_tick();
  } catch (const std::exception& e) {
    return fail(500, std::string("cannot stream: ") + e.what());
  }
  if (ticking_ && !finishing_) arm_timer();
}

// ---- writing ------------------------------------------------------------------------------------

void WebSocketSession::enqueue(Out o) {
  if (closed_) return;
  if (o.kind == MessageKind::kFrame) {
    if (frames_queued_ >= ctx_->limits.ws_queue_frames) {
      // Slow viewer: drop its oldest waiting frame (never a control message).
      for (auto it = queue_.begin(); it != queue_.end(); ++it) {
        if (it->kind == MessageKind::kFrame) {
          queue_.erase(it);
          --frames_queued_;
          ++dropped_;
          break;
        }
      }
    }
    queue_.push_back(std::move(o));
    ++frames_queued_;
    return do_write();
  }
  if (o.kind == MessageKind::kStatus) {
    // A newer status replaces one still waiting: a viewer needs the latest, not each.
    for (auto& q : queue_)
      if (q.kind == MessageKind::kStatus) {
        q.text = std::move(o.text);
        return;
      }
  }
  if ((o.kind == MessageKind::kEvent || o.kind == MessageKind::kStatus) && texts_queued_ >= ctx_->limits.ws_max_texts) {
    // Too many control messages waiting: drop the oldest event (counted, told in status/final).
    auto it = std::find_if(queue_.begin(), queue_.end(), [](const Out& q) { return q.kind == MessageKind::kEvent; });
    if (it == queue_.end()) {
      if (o.kind == MessageKind::kEvent) ++events_dropped_;
      return;
    }
    queue_.erase(it);
    --texts_queued_;
    ++events_dropped_;
  }
  queue_.push_back(std::move(o));
  ++texts_queued_;
  do_write();
}

void WebSocketSession::do_write() {
  while (!busy_ && !closed_ && !queue_.empty()) {
    Out o = std::move(queue_.front());
    queue_.pop_front();
    if (o.kind != MessageKind::kFrame) {
      --texts_queued_;
      writing_ = std::move(o.text);
      ctx_->ws_budget.acquire(budget_id_, writing_.size(), true);  // never dropped
      if (o.is_frame_text) ++frames_sent_;
      return start_write();
    }
    --frames_queued_;
    // Built on the frame pool, written when it comes back; one frame in flight per viewer. The
    // budget is asked when the frame is built (write_built), not while it waits for the pool: a
    // viewer that reads must not look like one holding bytes, however busy the pool is.
    busy_ = true;
    const std::int64_t seq = seq_++, dropped = dropped_;
    auto job = [self = shared_from_this(), build = std::move(o.build), seq, dropped, estimate = o.estimate] {
      std::string text;
      try {
        text = build(seq, dropped);
      } catch (const std::exception&) {  // e.g. out of memory: the frame is lost, and counted
      }
      net::post(self->ws_.get_executor(), [self, text = std::move(text), estimate]() mutable {
        self->write_built(std::move(text), estimate);
      });
    };
    if (!ctx_->frames) {
      job();
      return;
    }
    if (ctx_->frames->post(std::move(job))) return;
    busy_ = false;  // the frame pool is full: this frame is lost (the next says so)
    ++dropped_;
  }
}

void WebSocketSession::write_built(std::string text, std::size_t) {
  busy_ = false;
  if (closed_) return;
  // An empty text: the build failed. Over the budget of all viewers: the frame is lost (the
  // next says so), and the slowest viewer holding bytes is closed.
  if (text.empty() || !ctx_->ws_budget.acquire(budget_id_, text.size(), false)) {
    --seq_;  // one frame in flight per viewer: no later frame took a number yet
    ++dropped_;
    do_write();
    maybe_close();
    return;
  }
  writing_ = std::move(text);
  ++frames_sent_;
  start_write();
}

void WebSocketSession::start_write() {
  held_ = writing_.size();
  busy_ = true;
  bytes_sent_ += static_cast<std::int64_t>(writing_.size());
  ws_.text(true);
  ws_.async_write(net::buffer(writing_), beast::bind_front_handler(&WebSocketSession::on_write, shared_from_this()));
}

void WebSocketSession::on_write(beast::error_code ec, std::size_t) {
  busy_ = false;
  ctx_->ws_budget.release(budget_id_, held_);
  held_ = 0;
  std::string().swap(writing_);  // give the memory back, not just the length
  if (ec) {
    closed_ = true;
    timer_.cancel();
    return http::fail(*ctx_->log, ec, "ws write");
  }
  if (!finishing_) {
    try {
      stream_->on_drained();
    } catch (const std::exception& e) {  // e.g. a corrupt stored trace: say so, never crash the I/O thread
      fail(500, std::string("cannot stream: ") + e.what());
    }
  }
  if (!queue_.empty()) return do_write();
  maybe_close();
}

void WebSocketSession::maybe_close() {
  if (finishing_ && !busy_ && queue_.empty() && offloads_ == 0) do_close();
}

void WebSocketSession::evict() {
  if (closed_) return;
  // The viewer holding bytes the longest while the budget ran out: it stopped reading. Its
  // pending write cannot finish, so close the socket (that aborts the write and frees it).
  evicted_ = true;
  closed_ = true;
  timer_.cancel();
  ctx_->log->warn("ws {} closed: slowest viewer while the WebSocket memory budget ({} bytes) was used up", label_,
                  ctx_->ws_budget.budget());
  boost::system::error_code ignored;
  beast::get_lowest_layer(ws_).socket().shutdown(net::ip::tcp::socket::shutdown_both, ignored);
  beast::get_lowest_layer(ws_).socket().close(ignored);
}

void WebSocketSession::do_close() {
  if (closed_) return;
  closed_ = true;
  timer_.cancel();
  ws_.async_close(websocket::close_code::normal, [self = shared_from_this()](beast::error_code ec) {
    if (ec) http::fail(*self->ctx_->log, ec, "ws close");
  });
}

}  // namespace pealab::http

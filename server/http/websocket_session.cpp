#include "http/websocket_session.hpp"

#include <boost/asio/post.hpp>
#include <charconv>

#include "api/api.hpp"
#include "api/param_result.hpp"
#include "http/fail.hpp"
#include "http/work_pool.hpp"
#include "json/json_body.hpp"

namespace pealab::http {

namespace beast = boost::beast;
namespace websocket = boost::beast::websocket;
namespace net = boost::asio;
using Json = nlohmann::json;

namespace {
std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= s.size()) {
    const auto j = std::min(s.find(',', i), s.size());
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

std::string frame_text(std::int64_t seq, std::int64_t from, std::int64_t n, const api::TraceTable& t,
                       std::int64_t dropped) {
  std::string out = "{\"type\":\"frame\",\"seq\":" + std::to_string(seq) + ",\"from_step\":" + std::to_string(from) +
                    ",\"n\":" + std::to_string(n) + ",\"decimated\":" + (t.decimated ? "true" : "false") +
                    ",\"columns\":";
  api::append_columns_json(out, t);
  out += ",\"dropped\":" + std::to_string(dropped) + "}";
  return out;
}

// A serialized number with its comma: ~20 bytes at most for a double (shortest round trip).
constexpr std::size_t kBytesPerValue = 20;
}  // namespace

WebSocketSession::WebSocketSession(net::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx,
                                   ConnectionSlot slot, std::int64_t run_id, std::map<std::string, std::string> query)
    : ws_(std::move(socket)),
      timer_(ws_.get_executor()),
      ctx_(std::move(ctx)),
      slot_(std::move(slot)),
      run_id_(run_id),
      query_(std::move(query)) {
  if (auto it = query_.find("max_points"); it != query_.end()) {
    std::size_t v = 0;
    const auto r = std::from_chars(it->second.data(), it->second.data() + it->second.size(), v);
    // A decimated frame is at most ws_max_frame_rows rows (api.md).
    if (r.ec == std::errc() && v >= 2) max_points_ = std::min(v, ctx_->limits.ws_max_frame_rows);
  }
}

WebSocketSession::~WebSocketSession() {
  if (budget_id_) ctx_->ws_budget.leave(budget_id_);
  ctx_->log->info("ws run={} frames={} dropped={} events_dropped={} bytes={} s={:.1f}{}", run_id_, frames_sent_,
                  dropped_, events_dropped_, bytes_sent_,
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
  if (ec) return fail(*ctx_->log, ec, "ws accept");
  std::weak_ptr<WebSocketSession> weak = shared_from_this();
  budget_id_ = ctx_->ws_budget.join([weak] {
    if (auto self = weak.lock()) net::post(self->ws_.get_executor(), [self] { self->evict(); });
  });
  do_read();
  // The first lookup reads the database: on the pool, then back to this strand.
  auto job = [self = shared_from_this()] {
    std::optional<Start> s;
    std::string error;
    try {
      s = self->lookup();
    } catch (const std::exception& e) {
      error = std::string("cannot stream: ") + e.what();
    }
    net::post(self->ws_.get_executor(), [self, s = std::move(s), error]() mutable {
      if (!s) return self->fail_stream(500, error);
      self->started(std::move(*s));
    });
  };
  if (!ctx_->light) return job();
  if (!ctx_->light->post(job)) fail_stream(503, "the server is busy: retry shortly");
}

WebSocketSession::Start WebSocketSession::lookup() const {
  const api::Api& api = ctx_->api;
  Start s;
  s.live = api.runs().find(run_id_);
  auto row = api.store().get_run(run_id_);
  if (!row) throw std::runtime_error("the run was deleted");
  if (!s.live && !db::is_terminal_status(row->status)) {
    // It ended between the lookups: read it again, now stored.
    row = api.store().get_run(run_id_);
    if (!row || !db::is_terminal_status(row->status)) throw std::runtime_error("the run is in an unknown state");
  }
  const auto all = api.channel_names(*row);
  s.names = {"t"};
  std::vector<std::string> asked = all;
  if (auto it = query_.find("channels"); it != query_.end() && !it->second.empty()) asked = split(it->second);
  for (const auto& c : asked)
    if (c != "t" && std::find(all.begin(), all.end(), c) != all.end() &&
        std::find(s.names.begin(), s.names.end(), c) == s.names.end())
      s.names.push_back(c);

  Json params = Json::object();
  if (s.live) {
    params = s.live->params();
    s.last_status = s.live->status();
  } else if (auto cfg = Json::parse(row->config_json, nullptr, false); cfg.is_object()) {
    params = cfg["controller"].value("params", Json::object());
  }
  Json hello = {{"type", "hello"}, {"run", api.summary(*row)}, {"channels", s.names}, {"dt", row->dt},
                {"total_steps", row->total_steps}, {"params", params}};
  s.hello = hello.dump();
  if (!s.live) {
    const auto ch = api.store().channels(run_id_);
    s.stored_rows = ch.empty() ? 0 : ch[0].samples;
  }
  return s;
}

void WebSocketSession::started(Start s) {
  if (closed_) return;
  started_ = true;
  live_ = std::move(s.live);
  names_ = std::move(s.names);
  stored_rows_ = s.stored_rows;
  last_status_ = std::move(s.last_status);
  rows_per_frame_ = static_cast<std::int64_t>(std::clamp<std::size_t>(
      ctx_->limits.ws_frame_bytes / (names_.size() * kBytesPerValue), 64, ctx_->limits.ws_max_frame_rows));
  enqueue_text(std::move(s.hello));
  if (!live_) return pump_stored();
  arm_timer();
}

void WebSocketSession::fail_stream(unsigned status, const std::string& message) {
  enqueue_text(Json{{"type", "error"}, {"status", status}, {"error", message}}.dump());
  closing_ = true;
  if (!busy_ && queue_.empty()) do_close();
}

void WebSocketSession::do_read() {
  ws_.async_read(in_, beast::bind_front_handler(&WebSocketSession::on_read, shared_from_this()));
}

void WebSocketSession::on_read(beast::error_code ec, std::size_t) {
  if (ec) {
    closed_ = true;
    timer_.cancel();
    return fail(*ctx_->log, ec, "ws read");
  }
  const std::string text = beast::buffers_to_string(in_.data());
  in_.consume(in_.size());
  Json msg;
  try {
    msg = json::parse_body(text);  // bounded nesting, like every REST body
  } catch (const std::exception&) {
    msg = Json();
  }
  if (!msg.is_object() || !msg.contains("set")) {
    enqueue_text(Json{{"type", "error"}, {"error", "expected {\"set\": {\"name\": value}}"}}.dump());
  } else {
    ctx_->api.runs().set_params(run_id_, msg["set"], [self = shared_from_this()](runs::ParamResult r) {
      net::post(self->ws_.get_executor(), [self, r = std::move(r)]() mutable {
        Json body = api::param_body(r);
        body["type"] = api::param_status(r) == 200 ? "ack" : "error";
        self->enqueue_text(body.dump());
      });
    });
  }
  do_read();
}

void WebSocketSession::arm_timer() {
  timer_.expires_after(ctx_->limits.frame_period);
  timer_.async_wait(beast::bind_front_handler(&WebSocketSession::on_tick, shared_from_this()));
}

void WebSocketSession::on_tick(beast::error_code ec) {
  if (ec || closed_ || closing_) return;
  pump(true);
  if (!final_queued_) arm_timer();
}

void WebSocketSession::pump(bool tick) {
  if (!live_ || final_queued_ || closed_) return;
  const runs::LiveState state = live_->state();
  if (state != runs::LiveState::kQueued) {
    const std::int64_t published = live_->published();
    const std::int64_t max_rows =
        max_points_ ? static_cast<std::int64_t>(ctx_->limits.ws_max_frame_rows) : rows_per_frame_;
    // On a tick: what is new (a slow viewer then drops old frames). After a write: only when
    // nothing is waiting, so a late viewer catches up, frame by small frame, as fast as it reads.
    if (published > cursor_ && (tick || frames_queued_ == 0)) {
      const std::int64_t n = std::min(published - cursor_, max_rows);
      enqueue_frame(cursor_, n);
      cursor_ += n;
    }
  }
  if (!tick) return;
  std::vector<runs::LiveEvent> events;
  events_seen_ = live_->events_since(events_seen_, events);
  for (const auto& e : events)
    enqueue_text(Json{{"type", "event"},
                      {"event", {{"t", e.t ? Json(*e.t) : Json(nullptr)}, {"kind", e.kind}, {"payload", e.payload}}}}
                     .dump(),
                 Kind::kEvent);
  const std::string status = live_->status();
  if (status != last_status_ || ++ticks_ % 8 == 0) {
    last_status_ = status;
    const std::int64_t steps = live_->published(), total = live_->total_steps();
    enqueue_text(Json{{"type", "status"},
                      {"status", status},
                      {"progress", total > 0 ? static_cast<double>(steps) / static_cast<double>(total) : 0.0},
                      {"t", steps > 0 ? live_->time_of(steps - 1) : live_->time_of(0)},
                      {"steps", steps},
                      {"dropped", dropped_},
                      {"events_dropped", events_dropped_}}
                     .dump(),
                 Kind::kStatus);
  }
  if (live_->on_stage() && ticks_ % 8 == 0) {  // a stage run's live Timing panel, ~4 times a second
    Json timing = live_->live_timing();
    if (!timing.is_null()) enqueue_text(Json{{"type", "timing"}, {"timing", std::move(timing)}}.dump());
  }
  if (state == runs::LiveState::kDone && cursor_ >= live_->published()) {
    if (auto f = live_->final_result())
      send_final(f->status, f->metrics, f->error ? Json(*f->error) : Json(nullptr), f->timing);
  }
}

void WebSocketSession::pump_stored() {
  if (!started_ || final_queued_ || closed_ || closing_ || building_ || !queue_.empty()) return;
  const auto self = shared_from_this();
  if (cursor_ < stored_rows_ && max_points_) {
    if (replay_) return replay_slice();
    // The whole stored run, decimated: it reads every sample of the channels asked, so it is a
    // large answer (at most max_large_responses at once; 413 beyond max_response_values out).
    building_ = true;
    auto job = [self] {
      std::optional<api::TraceTable> table;
      std::vector<std::size_t> rows;
      unsigned status = 0;
      std::string error;
      try {
        const api::Api& api = self->ctx_->api;
        api::Api::LargeSlot slot;
        const double c = static_cast<double>(self->names_.size());
        const double n = static_cast<double>(self->stored_rows_);
        const double kept = std::min(n, static_cast<double>(std::max<std::size_t>(
                                            self->max_points_, 2 + 2 * (self->names_.size() - 1))));
        api.admit_answer(n * c, kept * c, slot);
        table = api.stored_trace(self->run_id_, self->names_, std::nullopt, std::nullopt);
        std::vector<std::span<const double>> channels;
        for (std::size_t i = 1; i < table->columns.size(); ++i) channels.emplace_back(table->columns[i]);
        rows = api::minmax_rows(channels, table->rows(), self->max_points_);
        if (rows.size() < table->rows()) api::keep_rows(*table, rows);
      } catch (const api::ApiError& e) {
        status = e.status();
        error = e.what();
        table.reset();
      } catch (const std::exception& e) {
        status = 500;
        error = e.what();
        table.reset();
      }
      net::post(self->ws_.get_executor(), [self, table = std::move(table), rows = std::move(rows), status,
                                           error]() mutable {
        self->building_ = false;
        if (!table) return self->fail_stream(status, error);
        std::size_t bytes = 0;
        for (const auto& col : table->columns) bytes += col.size() * sizeof(double);
        // The kept rows stay in memory until sent: they count against the budget too.
        if (!self->ctx_->ws_budget.acquire(self->budget_id_, bytes, false))
          return self->fail_stream(503, "the server holds too much WebSocket data for viewers: retry shortly");
        self->replay_held_ = bytes;
        self->replay_ = std::move(*table);
        self->replay_rows_ = std::move(rows);
        self->pump_stored();
      });
    };
    if (!ctx_->heavy) return job();
    if (!ctx_->heavy->post(job)) {
      building_ = false;
      fail_stream(503, "the server is busy building large answers: retry shortly");
    }
    return;
  }
  if (cursor_ < stored_rows_) {
    // The next window, read and serialized on the pool; one frame in flight per viewer.
    const std::int64_t from = cursor_, n = std::min(stored_rows_ - cursor_, rows_per_frame_);
    const std::int64_t seq = seq_++;
    cursor_ += n;
    building_ = true;
    auto job = [self, from, n, seq, dropped = dropped_] {
      std::string text, error;
      try {
        api::TraceTable t;
        for (auto& c : self->ctx_->api.store().load_channels(self->run_id_, self->names_, from, from + n)) {
          t.names.push_back(c.name);
          t.columns.push_back(std::move(c.samples));
        }
        text = frame_text(seq, from, n, t, dropped);
      } catch (const std::exception& e) {
        error = e.what();
      }
      net::post(self->ws_.get_executor(), [self, text = std::move(text), error]() mutable {
        self->building_ = false;
        if (!error.empty()) return self->fail_stream(500, "cannot read the trace: " + error);
        self->enqueue_text(std::move(text), Kind::kMessage, true);
      });
    };
    if (!ctx_->light) return job();
    if (!ctx_->light->post(job)) {
      building_ = false;
      fail_stream(503, "the server is busy: retry shortly");
    }
    return;
  }
  // Everything sent: the final message, read on the pool.
  building_ = true;
  auto job = [self] {
    std::optional<db::RunRow> row;
    try {
      row = self->ctx_->api.store().get_run(self->run_id_);
    } catch (const std::exception&) {
    }
    net::post(self->ws_.get_executor(), [self, row = std::move(row)] {
      self->building_ = false;
      if (!row) return self->do_close();
      Json metrics = nullptr;
      if (row->metrics_json) metrics = Json::parse(*row->metrics_json, nullptr, false);
      Json timing = nullptr;  // a stage run's real-time figures
      if (row->timing_json) timing = Json::parse(*row->timing_json, nullptr, false);
      if (timing.is_discarded()) timing = nullptr;
      self->send_final(row->status, metrics, row->error ? Json(*row->error) : Json(nullptr), std::move(timing));
    });
  };
  if (!ctx_->light) return job();
  if (!ctx_->light->post(job)) {
    building_ = false;
    fail_stream(503, "the server is busy: retry shortly");
  }
}

void WebSocketSession::replay_slice() {
  const std::size_t rows = replay_->rows();
  if (replay_pos_ >= rows) {
    cursor_ = stored_rows_;
    ctx_->ws_budget.release(budget_id_, replay_held_);
    replay_held_ = 0;
    replay_.reset();
    std::vector<std::size_t>().swap(replay_rows_);
    return pump_stored();
  }
  const std::size_t b = replay_pos_, e = std::min(rows, b + static_cast<std::size_t>(rows_per_frame_));
  api::TraceTable t;
  t.names = replay_->names;
  t.decimated = replay_->decimated;
  for (const auto& col : replay_->columns)
    t.columns.emplace_back(col.begin() + static_cast<std::ptrdiff_t>(b), col.begin() + static_cast<std::ptrdiff_t>(e));
  // Each slice covers the original steps from its first kept row to the next slice's first,
  // so consecutive slices leave no step gap (a viewer marks gaps by from_step).
  const auto from = static_cast<std::int64_t>(replay_rows_.empty() ? b : replay_rows_[b]);
  const auto to = e < rows ? static_cast<std::int64_t>(replay_rows_.empty() ? e : replay_rows_[e]) : stored_rows_;
  replay_pos_ = e;
  enqueue_text(frame_text(seq_++, from, to - from, t, dropped_), Kind::kMessage, true);
}

void WebSocketSession::send_final(const std::string& status, Json metrics, Json error, Json timing) {
  Json f = {{"type", "final"}, {"status", status}, {"metrics", std::move(metrics)}, {"error", std::move(error)}};
  if (!timing.is_null()) f["timing"] = std::move(timing);
  f["dropped"] = dropped_;
  f["events_dropped"] = events_dropped_;
  final_queued_ = true;
  timer_.cancel();
  enqueue_text(f.dump());
}

void WebSocketSession::enqueue_text(std::string text, Kind kind, bool is_frame_text) {
  if (closed_) return;
  if (kind == Kind::kStatus) {
    // A newer status replaces one still waiting: a viewer needs the latest, not each.
    for (auto& o : queue_)
      if (o.kind == Kind::kStatus) {
        o.text = std::move(text);
        return;
      }
  }
  if ((kind == Kind::kEvent || kind == Kind::kStatus) && texts_queued_ >= ctx_->limits.ws_max_texts) {
    // Too many control messages waiting: drop the oldest event (counted, told in status/final).
    auto it = std::find_if(queue_.begin(), queue_.end(), [](const Out& o) { return o.kind == Kind::kEvent; });
    if (it == queue_.end()) {
      if (kind == Kind::kEvent) ++events_dropped_;
      return;
    }
    queue_.erase(it);
    --texts_queued_;
    ++events_dropped_;
  }
  Out o;
  o.kind = kind;
  o.text = std::move(text);
  o.is_frame_text = is_frame_text;
  queue_.push_back(std::move(o));
  ++texts_queued_;
  do_write();
}

void WebSocketSession::enqueue_frame(std::int64_t from, std::int64_t n) {
  if (frames_queued_ >= ctx_->limits.ws_queue_frames) {
    // Slow viewer: drop its oldest waiting frame (never a control message).
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (it->kind == Kind::kFrame) {
        queue_.erase(it);
        --frames_queued_;
        ++dropped_;
        break;
      }
    }
  }
  Out o;
  o.kind = Kind::kFrame;
  o.from = from;
  o.n = n;
  queue_.push_back(std::move(o));
  ++frames_queued_;
  do_write();
}

std::size_t WebSocketSession::estimate_bytes(std::int64_t rows) const {
  std::size_t r = static_cast<std::size_t>(rows);
  if (max_points_) r = std::min(r, std::max(max_points_, 2 + 2 * (names_.size() - 1)));
  return 128 + r * names_.size() * kBytesPerValue;
}

std::string WebSocketSession::build_live_frame(const Out& o) {
  api::TraceTable t = api::Api::live_rows(*live_, names_, static_cast<std::size_t>(o.from),
                                           static_cast<std::size_t>(o.from + o.n));
  if (max_points_) api::decimate(t, max_points_);
  return frame_text(seq_++, o.from, o.n, t, dropped_);
}

void WebSocketSession::do_write() {
  while (!busy_ && !closed_ && !queue_.empty()) {
    Out o = std::move(queue_.front());
    queue_.pop_front();
    if (o.kind == Kind::kFrame) {
      --frames_queued_;
      const std::size_t estimate = estimate_bytes(o.n);
      if (!ctx_->ws_budget.acquire(budget_id_, estimate, false)) {
        ++dropped_;  // over the budget of all viewers: this frame is lost (the next says so)
        continue;
      }
      writing_ = build_live_frame(o);
      // Account what the frame really holds.
      if (writing_.size() > estimate) ctx_->ws_budget.acquire(budget_id_, writing_.size() - estimate, true);
      else ctx_->ws_budget.release(budget_id_, estimate - writing_.size());
      ++frames_sent_;
    } else {
      --texts_queued_;
      writing_ = std::move(o.text);
      ctx_->ws_budget.acquire(budget_id_, writing_.size(), true);  // never dropped
      if (o.is_frame_text) ++frames_sent_;
    }
    held_ = writing_.size();
    busy_ = true;
    bytes_sent_ += static_cast<std::int64_t>(writing_.size());
    ws_.text(true);
    ws_.async_write(net::buffer(writing_), beast::bind_front_handler(&WebSocketSession::on_write, shared_from_this()));
  }
}

void WebSocketSession::on_write(beast::error_code ec, std::size_t) {
  busy_ = false;
  ctx_->ws_budget.release(budget_id_, held_);
  held_ = 0;
  std::string().swap(writing_);  // give the memory back, not just the length
  if (ec) {
    closed_ = true;
    timer_.cancel();
    return fail(*ctx_->log, ec, "ws write");
  }
  if (live_) {
    pump(false);
  } else {
    try {
      pump_stored();
    } catch (const std::exception& e) {  // e.g. a corrupt stored trace: say so, never crash the I/O thread
      enqueue_text(Json{{"type", "error"}, {"error", std::string("cannot stream: ") + e.what()}}.dump());
      closing_ = true;
    }
  }
  if (!queue_.empty()) return do_write();
  if ((final_queued_ || closing_) && !building_) do_close();
}

void WebSocketSession::evict() {
  if (closed_) return;
  // The viewer holding bytes the longest while the budget ran out: it stopped reading. Its
  // pending write cannot finish, so close the socket (that aborts the write and frees it).
  evicted_ = true;
  closed_ = true;
  timer_.cancel();
  ctx_->log->warn("ws run={} closed: slowest viewer while the WebSocket memory budget ({} bytes) was used up", run_id_,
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
    if (ec) fail(*self->ctx_->log, ec, "ws close");
  });
}

}  // namespace pealab::http

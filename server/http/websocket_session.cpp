#include "http/websocket_session.hpp"

#include <boost/asio/post.hpp>
#include <charconv>

#include "api/api.hpp"
#include "api/param_result.hpp"
#include "http/fail.hpp"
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
    if (r.ec == std::errc() && v >= 2) max_points_ = v;
  }
}

WebSocketSession::~WebSocketSession() {
  ctx_->log->info("ws run={} frames={} dropped={} bytes={} s={:.1f}", run_id_, frames_sent_, dropped_, bytes_sent_,
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - opened_).count());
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
  try {
    start();
  } catch (const std::exception& e) {
    enqueue_text(Json{{"type", "error"}, {"error", std::string("cannot stream: ") + e.what()}}.dump());
    closing_ = true;
  }
}

void WebSocketSession::start() {
  const api::Api& api = ctx_->api;
  live_ = api.runs().find(run_id_);
  auto row = api.store().get_run(run_id_);
  if (!row) throw std::runtime_error("the run was deleted");
  if (!live_ && !db::is_terminal_status(row->status)) {
    // It ended between the lookups: read it again, now stored.
    row = api.store().get_run(run_id_);
    if (!row || !db::is_terminal_status(row->status)) throw std::runtime_error("the run is in an unknown state");
  }
  const auto all = api.channel_names(*row);
  names_ = {"t"};
  std::vector<std::string> asked = all;
  if (auto it = query_.find("channels"); it != query_.end() && !it->second.empty()) asked = split(it->second);
  for (const auto& c : asked)
    if (c != "t" && std::find(all.begin(), all.end(), c) != all.end() &&
        std::find(names_.begin(), names_.end(), c) == names_.end())
      names_.push_back(c);

  Json params = Json::object();
  if (live_) {
    params = live_->params();
  } else if (auto cfg = Json::parse(row->config_json, nullptr, false); cfg.is_object()) {
    params = cfg["controller"].value("params", Json::object());
  }
  Json hello = {{"type", "hello"}, {"run", api.summary(*row)}, {"channels", names_}, {"dt", row->dt},
                {"total_steps", row->total_steps}, {"params", params}};
  enqueue_text(hello.dump());
  if (!live_) {
    const auto ch = api.store().channels(run_id_);
    stored_rows_ = ch.empty() ? 0 : ch[0].samples;
    pump_stored();
  } else {
    last_status_ = live_->status();
    arm_timer();
  }
  do_read();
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
    const auto max_rows = static_cast<std::int64_t>(ctx_->limits.ws_max_frame_rows);
    // On a tick: everything new (a slow viewer then drops old frames). After a write: only
    // when nothing is waiting, so a late viewer catches up as fast as it reads.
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
                     .dump());
  const std::string status = live_->status();
  if (status != last_status_ || ++ticks_ % 8 == 0) {
    last_status_ = status;
    const std::int64_t steps = live_->published(), total = live_->total_steps();
    enqueue_text(Json{{"type", "status"},
                      {"status", status},
                      {"progress", total > 0 ? static_cast<double>(steps) / static_cast<double>(total) : 0.0},
                      {"t", steps > 0 ? live_->time_of(steps - 1) : live_->time_of(0)},
                      {"steps", steps}}
                     .dump());
  }
  if (state == runs::LiveState::kDone && cursor_ >= live_->published()) {
    if (auto f = live_->final_result())
      send_final(f->status, f->metrics, f->error ? Json(*f->error) : Json(nullptr), f->timing);
  }
}

void WebSocketSession::pump_stored() {
  if (final_queued_ || closed_ || !queue_.empty()) return;
  const api::Api& api = ctx_->api;
  if (cursor_ < stored_rows_) {
    api::TraceTable t;
    std::int64_t n = 0;
    if (max_points_) {  // the whole stored run, decimated, in one frame
      t = api.stored_trace(run_id_, names_, std::nullopt, std::nullopt);
      n = stored_rows_;
      api::decimate(t, max_points_);
    } else {
      n = std::min<std::int64_t>(stored_rows_ - cursor_, static_cast<std::int64_t>(ctx_->limits.ws_max_frame_rows));
      for (auto& c : api.store().load_channels(run_id_, names_, cursor_, cursor_ + n)) {
        t.names.push_back(c.name);
        t.columns.push_back(std::move(c.samples));
      }
    }
    Out o;
    o.text = frame_text(seq_++, cursor_, n, t, dropped_);
    queue_.push_back(std::move(o));
    cursor_ += n;
    return do_write();
  }
  const auto row = api.store().get_run(run_id_);
  if (!row) return do_close();
  Json metrics = nullptr;
  if (row->metrics_json) metrics = Json::parse(*row->metrics_json, nullptr, false);
  Json timing = nullptr;
  send_final(row->status, metrics, row->error ? Json(*row->error) : Json(nullptr), timing);
}

void WebSocketSession::send_final(const std::string& status, Json metrics, Json error, Json timing) {
  Json f = {{"type", "final"}, {"status", status}, {"metrics", std::move(metrics)}, {"error", std::move(error)}};
  if (!timing.is_null()) f["timing"] = std::move(timing);
  f["dropped"] = dropped_;
  final_queued_ = true;
  timer_.cancel();
  enqueue_text(f.dump());
}

void WebSocketSession::enqueue_text(std::string text) {
  if (closed_) return;
  Out o;
  o.text = std::move(text);
  queue_.push_back(std::move(o));
  do_write();
}

void WebSocketSession::enqueue_frame(std::int64_t from, std::int64_t n) {
  if (frames_queued_ >= ctx_->limits.ws_queue_frames) {
    // Slow viewer: drop its oldest waiting frame (never a control message).
    for (auto it = queue_.begin(); it != queue_.end(); ++it) {
      if (it->frame) {
        queue_.erase(it);
        --frames_queued_;
        ++dropped_;
        break;
      }
    }
  }
  Out o;
  o.frame = true;
  o.from = from;
  o.n = n;
  queue_.push_back(std::move(o));
  ++frames_queued_;
  do_write();
}

std::string WebSocketSession::build_live_frame(const Out& o) {
  api::TraceTable t = api::Api::live_rows(*live_, names_, static_cast<std::size_t>(o.from),
                                           static_cast<std::size_t>(o.from + o.n));
  if (max_points_) api::decimate(t, max_points_);
  return frame_text(seq_++, o.from, o.n, t, dropped_);
}

void WebSocketSession::do_write() {
  if (busy_ || closed_ || queue_.empty()) return;
  Out o = std::move(queue_.front());
  queue_.pop_front();
  if (o.frame) {
    --frames_queued_;
    writing_ = build_live_frame(o);
    ++frames_sent_;
  } else {
    writing_ = std::move(o.text);
    if (writing_.rfind("{\"type\":\"frame\"", 0) == 0) ++frames_sent_;
  }
  busy_ = true;
  bytes_sent_ += static_cast<std::int64_t>(writing_.size());
  ws_.text(true);
  ws_.async_write(net::buffer(writing_), beast::bind_front_handler(&WebSocketSession::on_write, shared_from_this()));
}

void WebSocketSession::on_write(beast::error_code ec, std::size_t) {
  busy_ = false;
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
  if (final_queued_ || closing_) do_close();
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

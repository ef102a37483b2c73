#include "http/http_session.hpp"

#include <boost/asio/dispatch.hpp>
#include <boost/asio/post.hpp>
#include <boost/beast/websocket/rfc6455.hpp>

#include "http/buffer_pool.hpp"
#include "http/fail.hpp"
#include "http/service.hpp"
#include "http/websocket_session.hpp"
#include "http/work_pool.hpp"

namespace pealab::http {

namespace beast = boost::beast;
namespace bhttp = boost::beast::http;
namespace net = boost::asio;

namespace {
// The request target as logged: token values never reach the log.
std::string redact(std::string target) {
  for (std::size_t p = target.find("token="); p != std::string::npos; p = target.find("token=", p + 1)) {
    if (p > 0 && target[p - 1] != '?' && target[p - 1] != '&') continue;
    const std::size_t b = p + 6, e = std::min(target.find('&', b), target.size());
    target.replace(b, e - b, "***");
  }
  return target;
}

std::string header(const bhttp::request_header<>& h, bhttp::field f) {
  auto it = h.find(f);
  return it == h.end() ? std::string() : std::string(it->value());
}

// A full pool: 503 at once, never an unbounded queue.
Response busy(const WorkPool& pool) {
  auto r = Response::error(503, "the server is busy (" + std::to_string(pool.max_pending()) + " " + pool.name() +
                                    " requests in progress): retry shortly");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}
// More answer bytes are being written than the budget (SessionLimits::answer_budget_bytes).
bool over_answer_budget(const ServerContext& ctx) { return ctx.answer_bytes.load() > ctx.limits.answer_budget_bytes; }

Response answers_waiting(const ServerContext& ctx) {
  auto r = Response::error(503, "the server is busy (more than " + std::to_string(ctx.limits.answer_budget_bytes >> 20) +
                                    " MiB of answers are waiting for clients to read them): retry shortly");
  r.headers.emplace_back("Retry-After", "1");
  return r;
}
}  // namespace

HttpSession::HttpSession(net::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx, ConnectionSlot slot)
    : stream_(std::move(socket)), ctx_(std::move(ctx)), slot_(std::move(slot)) {}

HttpSession::~HttpSession() { release_answer(); }

void HttpSession::release_answer() noexcept {
  ctx_->answer_bytes.fetch_sub(held_);
  held_ = 0;
}

void HttpSession::run() {
  net::dispatch(stream_.get_executor(), beast::bind_front_handler(&HttpSession::do_read, shared_from_this()));
}

void HttpSession::do_read() {
  parser_.emplace();
  parser_->header_limit(static_cast<std::uint32_t>(ctx_->limits.max_header));
  parser_->body_limit(ctx_->limits.max_body);
  header_deadline_ = std::chrono::steady_clock::now() + ctx_->limits.read_timeout;
  header_bytes_ = false;
  if (buffer_.size() > 0) return parse_header();  // a pipelined request is already here
  read_header_some();
}

// The header is read piece by piece (what bhttp::async_read_header does inside) so each read
// gets the short progress timeout, bounded by what is left of the whole-header limit.
void HttpSession::read_header_some() {
  const auto now = std::chrono::steady_clock::now();
  if (now >= header_deadline_) return do_close();
  const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(header_deadline_ - now);
  stream_.expires_after(std::min(left, ctx_->limits.header_progress_timeout));
  stream_.async_read_some(buffer_.prepare(8192),
                          beast::bind_front_handler(&HttpSession::on_header_some, shared_from_this()));
}

void HttpSession::on_header_some(beast::error_code ec, std::size_t bytes) {
  if (ec == beast::error::timeout) {
    if (header_bytes_)
      ctx_->log->info("http refused=header-timeout (no header progress for {} ms)",
                      ctx_->limits.header_progress_timeout.count());
    return do_close();  // idle keep-alive or a stalled header: nothing worth answering
  }
  if (ec == net::error::eof) return do_close();
  if (ec) return fail(*ctx_->log, ec, "read header");
  buffer_.commit(bytes);
  if (bytes > 0) header_bytes_ = true;
  parse_header();
}

void HttpSession::parse_header() {
  beast::error_code ec;
  while (buffer_.size() > 0 && !parser_->is_header_done()) {
    const std::size_t used = parser_->put(buffer_.data(), ec);
    buffer_.consume(used);
    if (ec == bhttp::error::need_more) {
      ec = {};
      break;
    }
    if (ec || used == 0) break;
  }
  if (ec || parser_->is_header_done()) return on_header(ec);
  read_header_some();
}

void HttpSession::refuse(unsigned status, const std::string& message, const std::string& field) {
  if (method_.empty()) method_ = "?";
  if (target_.empty()) target_ = "?";
  send(Response::error(status, message, field), false, false);
}

void HttpSession::on_header(beast::error_code ec) {
  started_ = std::chrono::steady_clock::now();
  method_.clear();
  target_.clear();
  if (ec == bhttp::error::body_limit || ec == bhttp::error::header_limit) {
    return refuse(ec == bhttp::error::body_limit ? 413 : 431,
                  ec == bhttp::error::body_limit
                      ? "request body larger than " + std::to_string(ctx_->limits.max_body) + " bytes"
                      : "request header too large");
  }
  // Beast stops at a malformed header (bad method, conflicting Content-Length and
  // Transfer-Encoding, two different Content-Lengths): say why instead of dropping the line.
  if (ec) return refuse(400, "malformed request header: " + ec.message());
  const auto& h = parser_->get();
  method_ = std::string(h.method_string());
  target_ = redact(std::string(h.target()));
  version_ = h.version();
  // Request smuggling: a proxy in front of us may frame the body by the other header. Beast
  // accepts two equal Content-Lengths and a non-chunked Transfer-Encoding before one; refuse all.
  const auto cl = h.count(bhttp::field::content_length), te = h.count(bhttp::field::transfer_encoding);
  if (cl > 1) return refuse(400, "more than one Content-Length header", "Content-Length");
  if (cl > 0 && te > 0)
    return refuse(400, "both Content-Length and Transfer-Encoding: send one", "Transfer-Encoding");
  if (te > 1 || (te == 1 && !beast::iequals(header(h, bhttp::field::transfer_encoding), "chunked")))
    return refuse(400, "only Transfer-Encoding: chunked is supported", "Transfer-Encoding");
  if (const auto len = parser_->content_length(); len && *len > ctx_->limits.max_body)
    return refuse(413, "request body of " + std::to_string(*len) + " bytes is larger than the limit of " +
                           std::to_string(ctx_->limits.max_body) + " bytes");
  if (beast::iequals(header(h, bhttp::field::expect), "100-continue")) {
    // curl sends this for bodies over 1 KiB and would otherwise wait a second for us.
    auto cont = std::make_shared<bhttp::response<bhttp::empty_body>>(bhttp::status::continue_, h.version());
    out_ = cont;
    stream_.expires_after(ctx_->limits.write_timeout);
    return bhttp::async_write(stream_, *cont, [self = shared_from_this()](beast::error_code ec2, std::size_t) {
      if (ec2) return fail(*self->ctx_->log, ec2, "write 100-continue");
      self->read_body();
    });
  }
  read_body();
}

void HttpSession::read_body() {
  stream_.expires_after(ctx_->limits.read_timeout);
  bhttp::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
}

void HttpSession::on_read(beast::error_code ec, std::size_t) {
  if (ec == bhttp::error::body_limit)
    return send(Response::error(413, "request body larger than " + std::to_string(ctx_->limits.max_body) + " bytes"),
                false, false);
  if (ec) return fail(*ctx_->log, ec, "read");
  handle(parser_->release());
}

void HttpSession::handle(BeastRequest breq) {
  Request req;
  req.method = std::string(breq.method_string());
  req.target = std::string(breq.target());
  req.authorization = header(breq, bhttp::field::authorization);
  req.host = header(breq, bhttp::field::host);
  req.host_headers = static_cast<unsigned>(breq.count(bhttp::field::host));
  req.version = breq.version();
  req.content_type = header(breq, bhttp::field::content_type);
  req.has_origin = breq.find(bhttp::field::origin) != breq.end();
  req.origin = header(breq, bhttp::field::origin);
  req.websocket = beast::websocket::is_upgrade(breq);
  if (!parse_target(req.target, req.path, req.query))
    return send(Response::error(400, "malformed request target"), false, false);
  const bool keep_alive = breq.keep_alive();
  const bool head = breq.method() == bhttp::verb::head;
  const Service& service = ctx_->service;
  const Lane lane = service.lane(req);
  WorkPool* pool = lane == Lane::kHeavy ? ctx_->heavy : lane == Lane::kLight ? ctx_->light : nullptr;

  if (req.websocket) {
    auto shared_req = std::make_shared<BeastRequest>(std::move(breq));
    auto open = [self = shared_from_this(), req, shared_req] {
      auto opening = std::make_shared<StreamOpening>();
      try {
        *opening = self->ctx_->service.open_stream(req);
        if (!opening->refusal && !opening->stream) opening->refusal = Response::error(404, "no WebSocket endpoint at " + req.path);
      } catch (const std::exception& e) {
        opening->refusal = Response::error(500, std::string("internal error: ") + e.what());
      }
      net::post(self->stream_.get_executor(), [self, req, shared_req, opening]() mutable {
        if (opening->refusal) return self->send(std::move(*opening->refusal), false, false);
        self->ctx_->log->info(
            "http method=GET path={} status=101 bytes=0 ms={:.2f}", req.path,
            std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - self->started_).count());
        std::make_shared<WebSocketSession>(self->stream_.release_socket(), self->ctx_, std::move(self->slot_),
                                           std::move(opening->stream))
            ->run(std::move(*shared_req));
      });
    };
    if (!pool) return open();
    if (!pool->post(std::move(open))) return send(busy(*pool), false, false);
    return;
  }
  req.body = std::move(breq.body());
  // Answers already held for clients still reading them (or not reading at all) bound what a
  // new large answer may add: checked here and again when its job starts (it may have waited).
  const bool large = lane == Lane::kHeavy;
  if (large && over_answer_budget(*ctx_)) return send(answers_waiting(*ctx_), keep_alive, head);
  // The answer may come from another thread (a pool, or the worker that applied a live tuning
  // change): come back to this session's strand to write.
  auto respond = [self = shared_from_this(), keep_alive, head](Response res) {
    net::post(self->stream_.get_executor(), [self, res = std::move(res), keep_alive, head]() mutable {
      self->send(std::move(res), keep_alive, head);
    });
  };
  if (!pool) return service.handle(req, std::move(respond));
  auto job = [self = shared_from_this(), req = std::move(req), respond, large]() mutable {
    if (large && over_answer_budget(*self->ctx_)) return respond(answers_waiting(*self->ctx_));
    try {
      self->ctx_->service.handle(req, respond);
    } catch (const std::exception& e) {
      respond(Response::error(500, std::string("internal error: ") + e.what()));
    }
  };
  if (!pool->post(std::move(job))) return send(busy(*pool), keep_alive, head);
}

void HttpSession::send(Response res, bool keep_alive, bool head) {
  auto out = std::make_shared<bhttp::response<bhttp::string_body>>(static_cast<bhttp::status>(res.status), version_);
  out->set(bhttp::field::server, "pealab/" PEALAB_VERSION);
  if (!res.content_type.empty()) out->set(bhttp::field::content_type, res.content_type);
  for (auto& [k, v] : res.headers) out->set(k, v);
  out->keep_alive(keep_alive);
  const std::size_t bytes = res.body.size();
  if (head) {
    out->content_length(bytes);
  } else {
    out->body() = std::move(res.body);
    if (res.status != 204 && res.status != 304) out->prepare_payload();
  }
  status_ = res.status;
  ctx_->log->info("http method={} path={} status={} bytes={} ms={:.2f}", method_, target_, status_, bytes,
                  std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started_).count());
  answer_ = out;
  release_answer();
  held_ = out->body().size();
  ctx_->answer_bytes.fetch_add(held_);
  stream_.expires_after(ctx_->limits.write_timeout);
  bhttp::async_write(stream_, *out,
                     beast::bind_front_handler(&HttpSession::on_write, shared_from_this(), out->need_eof()));
}

void HttpSession::on_write(bool close, beast::error_code ec, std::size_t) {
  out_.reset();
  release_answer();
  if (answer_) {  // a large body's buffer serves the next large answer (http/buffer_pool.hpp)
    BufferPool::shared().give(std::move(answer_->body()));
    answer_.reset();
  }
  if (ec) return fail(*ctx_->log, ec, "write");
  if (close) return do_close();
  do_read();
}

void HttpSession::do_close() {
  beast::error_code ec;
  stream_.socket().shutdown(net::ip::tcp::socket::shutdown_send, ec);
  // Read what the client still sends (e.g. the rest of a refused body) until it closes, so the
  // kernel does not reset the connection before the client has read our answer.
  drain_ = std::make_shared<std::array<char, 16384>>();
  stream_.expires_after(std::chrono::seconds(2));
  do_drain();
}

void HttpSession::do_drain() {
  stream_.async_read_some(net::buffer(*drain_), [self = shared_from_this()](beast::error_code ec, std::size_t n) {
    self->drained_ += n;
    if (!ec && self->drained_ < (64u << 20)) self->do_drain();
  });
}

}  // namespace pealab::http

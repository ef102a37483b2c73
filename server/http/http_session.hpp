#pragma once
// One HTTP/1.1 connection: reads a request (header first, so `Expect: 100-continue` and an
// oversized Content-Length are answered before the body), converts it to an http::Request, asks
// the Service, writes the answer, logs one line, and repeats while keep-alive. A WebSocket
// upgrade is opened by the Service (a refusal, or a Stream) and handed to a WebSocketSession. Every read and write has a timeout;
// the header must also make progress (a few seconds without a byte ends the connection: a
// slowloris client cannot hold a slot for the whole header timeout); the body has a size limit
// (413). Handlers that touch the database run on the server's work pools (Service::lane), never on
// this network thread; their answer is posted back to the session's strand.
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <array>
#include <chrono>
#include <memory>
#include <optional>

#include "http/context.hpp"
#include "http/message.hpp"

namespace pealab::http {

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(boost::asio::ip::tcp::socket&& socket, std::shared_ptr<ServerContext> ctx, ConnectionSlot slot);
  ~HttpSession();  ///< releases what its answer held of the answer budget
  void run();

 private:
  using BeastRequest = boost::beast::http::request<boost::beast::http::string_body>;

  void do_read();
  void read_header_some();
  void on_header_some(boost::beast::error_code ec, std::size_t bytes);
  void parse_header();
  void on_header(boost::beast::error_code ec);
  void refuse(unsigned status, const std::string& message, const std::string& field = "");
  void read_body();
  void on_read(boost::beast::error_code ec, std::size_t bytes);
  void handle(BeastRequest req);
  void send(Response res, bool keep_alive, bool head);
  void on_write(bool close, boost::beast::error_code ec, std::size_t bytes);
  void do_close();
  void do_drain();
  void release_answer() noexcept;

  boost::beast::tcp_stream stream_;
  boost::beast::flat_buffer buffer_;
  std::shared_ptr<ServerContext> ctx_;
  ConnectionSlot slot_;
  std::optional<boost::beast::http::request_parser<boost::beast::http::string_body>> parser_;
  std::shared_ptr<void> out_;  // the response being written
  std::shared_ptr<boost::beast::http::response<boost::beast::http::string_body>> answer_;  // its body goes back to BufferPool
  std::size_t held_ = 0;  // bytes of answer_ counted in ctx_->answer_bytes
  std::shared_ptr<std::array<char, 16384>> drain_;
  std::size_t drained_ = 0;
  std::chrono::steady_clock::time_point header_deadline_;  // the whole-header limit
  bool header_bytes_ = false;  // a byte of this request arrived
  // For the request log line.
  std::chrono::steady_clock::time_point started_;
  std::string method_, target_;
  unsigned status_ = 0;
  unsigned version_ = 11;
};

}  // namespace pealab::http

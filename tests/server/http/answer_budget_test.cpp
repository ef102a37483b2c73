// Answers waiting for clients that do not read them are bounded all together: while more than
// SessionLimits::answer_budget_bytes of answers are being written, a new request of the
// large-answer lane gets 503 + Retry-After (the other lanes still answer); once the slow
// readers are gone, it is answered again. Over real sockets, with a Service of this test's own.
#include <gtest/gtest.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/write.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include <chrono>
#include <memory>
#include <thread>
#include <vector>

#include "http/server.hpp"
#include "http/service.hpp"

using namespace pealab::http;
namespace beast = boost::beast;
namespace net = boost::asio;

namespace {

constexpr std::size_t kBig = std::size_t{16} << 20;

class BigAnswers : public Service {
 public:
  Lane lane(const Request& req) const override { return req.path == "/light" ? Lane::kLight : Lane::kHeavy; }
  void handle(const Request& req, Respond respond) const override {
    Response res;
    res.content_type = "text/plain";
    res.body = req.path == "/big" ? std::string(kBig, 'x') : std::string("small");
    respond(std::move(res));
  }
  StreamOpening open_stream(const Request&) const override {
    StreamOpening o;
    o.refusal = Response::error(404, "none");
    return o;
  }
};

class AnswerBudgetTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SessionLimits limits;
    limits.answer_budget_bytes = kBig + kBig / 2;  // one big answer held fits, two do not
    server_ = std::make_unique<Server>(
        service_, limits, std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>()), 2);
    port_ = server_->listen("127.0.0.1", 0).port();
    server_->start();
  }
  void TearDown() override { server_->stop(); }

  net::ip::tcp::endpoint endpoint() const { return {net::ip::make_address("127.0.0.1"), port_}; }

  // Status and Retry-After of one GET on a connection of its own.
  std::pair<unsigned, std::string> get(const std::string& path) {
    net::io_context ioc;
    beast::tcp_stream stream(ioc);
    stream.connect(endpoint());
    beast::http::request<beast::http::empty_body> req{beast::http::verb::get, path, 11};
    req.set(beast::http::field::host, "127.0.0.1");
    beast::http::write(stream, req);
    beast::flat_buffer buf;
    beast::http::response_parser<beast::http::string_body> res;
    res.body_limit(kBig * 2);
    beast::http::read(stream, buf, res);
    const auto& m = res.get();
    const auto it = m.find(beast::http::field::retry_after);
    return {m.result_int(), it == m.end() ? std::string() : std::string(it->value())};
  }

  // A client that asks for the big answer and never reads it (a small receive window).
  std::unique_ptr<net::ip::tcp::socket> never_reads(net::io_context& ioc) {
    auto s = std::make_unique<net::ip::tcp::socket>(ioc);
    s->open(net::ip::tcp::v4());
    s->set_option(net::socket_base::receive_buffer_size(4096));
    s->connect(endpoint());
    net::write(*s, net::buffer(std::string("GET /big HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n")));
    return s;
  }

  // Polls `path` until it answers `status` (at most `within`); the last status seen.
  unsigned until(const std::string& path, unsigned status, std::chrono::seconds within, std::string* retry = nullptr) {
    const auto end = std::chrono::steady_clock::now() + within;
    for (;;) {
      const auto [got, after] = get(path);
      if (retry) *retry = after;
      if (got == status || std::chrono::steady_clock::now() > end) return got;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }

  BigAnswers service_;
  std::unique_ptr<Server> server_;
  unsigned short port_ = 0;
};

}  // namespace

TEST_F(AnswerBudgetTest, SlowReadersHoldAtMostTheBudget) {
  EXPECT_EQ(get("/small").first, 200u);
  net::io_context ioc;
  std::vector<std::unique_ptr<net::ip::tcp::socket>> slow;
  slow.push_back(never_reads(ioc));
  EXPECT_EQ(until("/small", 200, std::chrono::seconds(1)), 200u) << "one big answer held is within the budget";
  slow.push_back(never_reads(ioc));
  std::string retry;
  EXPECT_EQ(until("/small", 503, std::chrono::seconds(10), &retry), 503u)
      << "two big answers held for clients that do not read exceed the budget";
  EXPECT_EQ(retry, "1");
  EXPECT_EQ(get("/light").first, 200u) << "other lanes still answer";
  for (auto& s : slow) s->close();  // the writes fail; what they held is released
  EXPECT_EQ(until("/small", 200, std::chrono::seconds(10)), 200u);
}

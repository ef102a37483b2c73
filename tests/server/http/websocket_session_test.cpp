// The WebSocket session as transport only, over a real socket: a Service of this test's own
// (no api/, runs/ or db/) opens a Stream that queues frames; each frame's builder notes the
// thread it ran on. Frames are serialised on the frame pool, never on a network thread, and they
// reach the viewer in order, numbered by the session; a refusal from the Service is the HTTP
// answer of the upgrade.
#include "http/websocket_session.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <boost/asio/connect.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/sinks/null_sink.h>
#include <spdlog/spdlog.h>

#include "http/server.hpp"
#include "http/service.hpp"

using namespace pealab::http;
using Json = nlohmann::json;
namespace beast = boost::beast;
namespace net = boost::asio;

namespace {

struct Counts {
  std::atomic<int> built{0}, built_on_network{0}, ticks{0};
};

// Sends a hello, then one frame per tick until `frames`, then a final message.
class CountingStream : public Stream {
 public:
  CountingStream(Counts& c, int frames) : c_(c), frames_(frames) {}
  void start(StreamSink& sink) override {
    sink_ = &sink;
    sink.send(R"({"type":"hello"})");
    sink.start_ticks();
  }
  void on_tick() override {
    ++c_.ticks;
    if (sent_ < frames_) {
      const int k = sent_++;
      sink_->send_frame(
          [&c = c_, k](std::int64_t seq, std::int64_t dropped) {
            ++c.built;
            if (on_network_thread()) ++c.built_on_network;
            return Json{{"type", "frame"}, {"seq", seq}, {"k", k}, {"dropped", dropped}}.dump();
          },
          64);
      return;
    }
    if (sink_->idle()) {
      sink_->send(R"({"type":"final"})");
      sink_->finish();
    }
  }
  void on_drained() override {}
  void on_message(const std::string&) override {}
  std::string describe() const override { return "test"; }

 private:
  Counts& c_;
  int frames_;
  int sent_ = 0;
  StreamSink* sink_ = nullptr;
};

class TestService : public Service {
 public:
  explicit TestService(Counts& c) : c_(c) {}
  Lane lane(const Request&) const override { return Lane::kLight; }
  void handle(const Request&, Respond respond) const override { respond(Response::error(404, "none")); }
  StreamOpening open_stream(const Request& req) const override {
    StreamOpening o;
    if (req.path != "/stream") o.refusal = Response::error(404, "no WebSocket endpoint at " + req.path);
    else o.stream = std::make_unique<CountingStream>(c_, 40);
    return o;
  }

 private:
  Counts& c_;
};

class WebSocketSessionTest : public ::testing::Test {
 protected:
  void SetUp() override {
    SessionLimits limits;
    limits.frame_period = std::chrono::milliseconds(2);
    server_ = std::make_unique<Server>(service_, limits, std::make_shared<spdlog::logger>("test", std::make_shared<spdlog::sinks::null_sink_mt>()), 2);
    port_ = server_->listen("127.0.0.1", 0).port();
    server_->start();
  }
  void TearDown() override { server_->stop(); }

  Counts counts_;
  TestService service_{counts_};
  std::unique_ptr<Server> server_;
  unsigned short port_ = 0;
};

}  // namespace

TEST_F(WebSocketSessionTest, FramesAreBuiltOffTheNetworkThreadsAndArriveInOrder) {
  net::io_context ioc;
  net::ip::tcp::resolver resolver(ioc);
  beast::websocket::stream<beast::tcp_stream> ws(ioc);
  beast::get_lowest_layer(ws).connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"), port_));
  ws.handshake("127.0.0.1:" + std::to_string(port_), "/stream");
  std::vector<Json> got;
  beast::flat_buffer buf;
  beast::error_code ec;
  while (!ec) {
    ws.read(buf, ec);
    if (ec) break;
    got.push_back(Json::parse(beast::buffers_to_string(buf.data())));
    buf.consume(buf.size());
  }
  ASSERT_GE(got.size(), 2u);
  EXPECT_EQ(got.front()["type"], "hello");
  EXPECT_EQ(got.back()["type"], "final");
  std::int64_t frames = 0, lost = 0;
  for (const auto& m : got) {
    if (m["type"] != "frame") continue;
    EXPECT_EQ(m["seq"].get<std::int64_t>(), frames) << "the session numbers frames in the order it builds them";
    lost = m["dropped"];
    ++frames;
  }
  EXPECT_EQ(frames + lost, 40) << "every frame is delivered or counted as dropped";
  EXPECT_GT(frames, 0);
  EXPECT_EQ(counts_.built.load(), frames);
  EXPECT_EQ(counts_.built_on_network.load(), 0) << "a frame was serialised on a network thread";
}

TEST_F(WebSocketSessionTest, ARefusalIsTheUpgradesAnswer) {
  net::io_context ioc;
  beast::tcp_stream stream(ioc);
  stream.connect(net::ip::tcp::endpoint(net::ip::make_address("127.0.0.1"), port_));
  beast::http::request<beast::http::empty_body> req{beast::http::verb::get, "/elsewhere", 11};
  req.set(beast::http::field::host, "127.0.0.1:" + std::to_string(port_));
  req.set(beast::http::field::upgrade, "websocket");
  req.set(beast::http::field::connection, "Upgrade");
  req.set(beast::http::field::sec_websocket_key, "dGhlIHNhbXBsZSBub25jZQ==");
  req.set(beast::http::field::sec_websocket_version, "13");
  beast::http::write(stream, req);
  beast::flat_buffer buf;
  beast::http::response<beast::http::string_body> res;
  beast::http::read(stream, buf, res);
  EXPECT_EQ(res.result_int(), 404u);
  EXPECT_NE(res.body().find("no WebSocket endpoint at /elsewhere"), std::string::npos) << res.body();
  EXPECT_EQ(counts_.ticks.load(), 0) << "no stream was started";
}

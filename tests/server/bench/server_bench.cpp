// pealab_server_bench HOST PORT: the lab server's figures, measured against a running server.
//  1. GET /api/runs/{id} from 50 keep-alive connections for a few seconds: requests/s, p50/p99.
//  2. POST /api/runs of a 10 s fast run (50,000 steps) until its result is stored, per controller.
//  3. GET of the full 50,000-sample trace of 4 channels (t, xd, x, u) as JSON.
//  4. 20 WebSocket viewers of one realtime run: frames delivered and dropped, and the run's pacing
//     (the final message's timing) against the same run watched by nobody.
#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace beast = boost::beast;
namespace http = beast::http;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;

namespace {

std::string g_host, g_port;

double ms_since(Clock::time_point t0) { return std::chrono::duration<double, std::milli>(Clock::now() - t0).count(); }

double pct(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// One keep-alive HTTP connection.
class Client {
 public:
  Client() : stream_(ioc_) {
    tcp::resolver r(ioc_);
    stream_.connect(r.resolve(g_host, g_port));
    stream_.socket().set_option(tcp::no_delay(true));
  }
  http::response<http::string_body> request(http::verb method, const std::string& target, const std::string& body = "") {
    http::request<http::string_body> req{method, target, 11};
    req.set(http::field::host, g_host);
    req.keep_alive(true);
    if (!body.empty()) {
      req.set(http::field::content_type, "application/json");
      req.body() = body;
      req.prepare_payload();
    }
    http::write(stream_, req);
    http::response_parser<http::string_body> parser;
    parser.body_limit(1u << 30);
    http::read(stream_, buffer_, parser);
    return parser.release();
  }
  Json json(http::verb method, const std::string& target, const std::string& body = "") {
    return Json::parse(request(method, target, body).body());
  }

 private:
  net::io_context ioc_;
  beast::tcp_stream stream_;
  beast::flat_buffer buffer_;
};

Json run_config(const std::string& controller, double duration, double settle, const char* pace) {
  return {{"name", "bench " + controller},
          {"duration", duration},
          {"settle", settle},
          {"reference", {{"type", "sine"}, {"amplitude", 2.0}, {"frequency", 1.0}, {"offset", 5.0}}},
          {"controller", {{"type", controller}, {"params", Json::object()}}},
          {"pace", pace}};
}

std::int64_t wait_done(Client& c, std::int64_t id) {
  for (;;) {
    const Json r = c.json(http::verb::get, "/api/runs/" + std::to_string(id));
    const std::string st = r["status"];
    if (st != "queued" && st != "running") return id;
    std::this_thread::sleep_for(std::chrono::microseconds(200));
  }
}

void bench_get_run(std::int64_t id, int connections, double seconds) {
  std::vector<std::vector<double>> lat(static_cast<std::size_t>(connections));
  std::atomic<bool> go{false}, stop{false};
  std::atomic<int> errors{0};
  std::vector<std::thread> threads;
  const std::string target = "/api/runs/" + std::to_string(id);
  for (int i = 0; i < connections; ++i)
    threads.emplace_back([&, i] {
      try {
        Client c;
        while (!go) std::this_thread::yield();
        while (!stop) {
          const auto t0 = Clock::now();
          auto res = c.request(http::verb::get, target);
          if (res.result_int() != 200) ++errors;
          lat[static_cast<std::size_t>(i)].push_back(ms_since(t0));
        }
      } catch (const std::exception&) {
        ++errors;
      }
    });
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  const auto t0 = Clock::now();
  go = true;
  std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
  stop = true;
  const double wall = ms_since(t0) / 1000.0;
  for (auto& t : threads) t.join();
  std::vector<double> all;
  for (auto& v : lat) all.insert(all.end(), v.begin(), v.end());
  std::printf("GET /api/runs/{id}, %d connections, %.1f s: %.0f requests/s, latency p50 %.2f ms, p99 %.2f ms, "
              "max %.2f ms, errors %d\n",
              connections, wall, static_cast<double>(all.size()) / wall, pct(all, 0.5), pct(all, 0.99), pct(all, 1.0),
              errors.load());
}

void bench_post_to_stored(const std::string& controller, int repeats) {
  Client c;
  std::vector<double> t;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    const Json r = c.json(http::verb::post, "/api/runs", run_config(controller, 10.0, 0.0, "fast").dump());
    wait_done(c, r["id"]);
    t.push_back(ms_since(t0));
  }
  std::printf("POST /api/runs of a 10 s fast run (50,000 steps, %s) to its stored result: median %.1f ms, "
              "p90 %.1f ms, min %.1f ms (%d runs)\n",
              controller.c_str(), pct(t, 0.5), pct(t, 0.9), pct(t, 0.0), repeats);
}

std::int64_t bench_trace(int repeats) {
  Client c;
  const Json r = c.json(http::verb::post, "/api/runs", run_config("open_loop", 10.0, 0.0, "fast").dump());
  const std::int64_t id = wait_done(c, r["id"]);
  const std::string target = "/api/runs/" + std::to_string(id) + "/trace?channels=xd,x,u";
  std::vector<double> t;
  std::size_t bytes = 0;
  for (int i = 0; i < repeats; ++i) {
    const auto t0 = Clock::now();
    auto res = c.request(http::verb::get, target);
    t.push_back(ms_since(t0));
    bytes = res.body().size();
  }
  const Json j = Json::parse(c.request(http::verb::get, target).body());
  std::printf("GET full trace, %lld samples x 4 channels as JSON (%.1f MB): median %.1f ms, p90 %.1f ms, min %.1f ms\n",
              static_cast<long long>(j["n"].get<std::int64_t>()), static_cast<double>(bytes) / 1e6, pct(t, 0.5),
              pct(t, 0.9), pct(t, 0.0));
  return id;
}

struct ViewerStats {
  std::int64_t frames = 0, samples = 0, dropped = 0;
  bool final = false;
};

Json watch_realtime(int viewers, double duration, std::vector<ViewerStats>& stats) {
  Client c;
  const Json r = c.json(http::verb::post, "/api/runs", run_config("olnn_smc", duration, 0.5, "realtime").dump());
  const std::string id = std::to_string(r["id"].get<std::int64_t>());
  stats.assign(static_cast<std::size_t>(viewers), {});
  std::vector<std::thread> threads;
  for (int i = 0; i < viewers; ++i)
    threads.emplace_back([&, i] {
      try {
        net::io_context ioc;
        tcp::resolver res(ioc);
        beast::websocket::stream<tcp::socket> ws(ioc);
        net::connect(ws.next_layer(), res.resolve(g_host, g_port));
        ws.read_message_max(1u << 30);
        ws.handshake(g_host, "/api/runs/" + id + "/stream");
        beast::flat_buffer b;
        auto& s = stats[static_cast<std::size_t>(i)];
        for (;;) {
          beast::error_code ec;
          ws.read(b, ec);
          if (ec) break;
          const Json m = Json::parse(beast::buffers_to_string(b.data()));
          b.consume(b.size());
          if (m["type"] == "frame") {
            ++s.frames;
            s.samples += m["n"].get<std::int64_t>();
            s.dropped = m["dropped"];
          } else if (m["type"] == "final") {
            s.final = true;
            s.dropped = m["dropped"];
          }
        }
      } catch (const std::exception& e) {
        std::fprintf(stderr, "viewer %d: %s\n", i, e.what());
      }
    });
  for (auto& t : threads) t.join();
  wait_done(c, std::stoll(id));
  const Json run = c.json(http::verb::get, "/api/runs/" + id);
  for (const auto& e : run["events"])
    if (e["kind"] == "status" && e["payload"].contains("timing")) return e["payload"]["timing"];
  return nullptr;
}

void bench_viewers(int viewers, double duration) {
  std::vector<ViewerStats> none, stats;
  const Json alone = watch_realtime(0, duration, none);
  const Json watched = watch_realtime(viewers, duration, stats);
  std::int64_t frames = 0, dropped = 0, samples = 0, finals = 0, min_frames = INT64_MAX;
  for (const auto& s : stats) {
    frames += s.frames;
    dropped += s.dropped;
    samples += s.samples;
    finals += s.final;
    min_frames = std::min(min_frames, s.frames);
  }
  const std::int64_t steps = static_cast<std::int64_t>((duration + 0.5) / 0.0002 + 0.5);
  std::printf("%d WebSocket viewers of a %.0f s realtime olnn_smc run: %lld frames delivered (%.1f per viewer per s, "
              "fewest %lld), %lld dropped, %lld of %lld samples each on average, %lld/%d got the final message\n",
              viewers, duration, static_cast<long long>(frames),
              static_cast<double>(frames) / viewers / (duration + 0.5), static_cast<long long>(min_frames),
              static_cast<long long>(dropped), static_cast<long long>(samples / std::max(1, viewers)),
              static_cast<long long>(steps), static_cast<long long>(finals), viewers);
  auto line = [](const char* who, const Json& t) {
    if (t.is_null()) return std::printf("  %s: no timing\n", who), void();
    std::printf("  run pacing %s: chunk %.1f ms (%d steps), wake-up lateness p50 %.3f ms, p99 %.3f ms, max %.3f ms, "
                "core time per chunk mean %.3f ms, max %.3f ms, overruns %d\n",
                who, t["period_ms"].get<double>(), t["chunk_steps"].get<int>(), t["late_ms_p50"].get<double>(),
                t["late_ms_p99"].get<double>(), t["late_ms_max"].get<double>(), t["advance_ms_mean"].get<double>(),
                t["advance_ms_max"].get<double>(), t["overruns"].get<int>());
  };
  line("watched by nobody", alone);
  line("watched by 20", watched);
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 3) {
    std::fprintf(stderr, "usage: pealab_server_bench HOST PORT [seconds]\n");
    return 2;
  }
  g_host = argv[1];
  g_port = argv[2];
  const double seconds = argc > 3 ? std::stod(argv[3]) : 5.0;
  try {
    Client c;
    const Json r = c.json(http::verb::post, "/api/runs", run_config("olnn_smc", 1.0, 0.1, "fast").dump());
    const std::int64_t id = wait_done(c, r["id"]);
    bench_get_run(id, 50, seconds);
    for (const char* ctl : {"open_loop", "pid_dob", "olnn_smc"}) bench_post_to_stored(ctl, 20);
    bench_trace(30);
    bench_viewers(20, 5.0);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "pealab_server_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}

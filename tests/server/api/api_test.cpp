// The REST handlers through Api::handle, without sockets: a temporary database, a real
// RunManager, and Requests built by hand.
#include "api/api.hpp"
#include "api/routes.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <future>
#include <thread>

#include "db/temp_db.hpp"
#include "http/work_pool.hpp"

using namespace pealab;
using Json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

const char* kToken = "0123456789abcdef-test-token";

Json small_run(double duration = 0.2) {
  return {{"name", "api test"}, {"duration", duration}, {"settle", 0.05},
          {"reference", {{"type", "sine"}, {"amplitude", 2.0}, {"frequency", 1.0}, {"offset", 5.0}}}};
}

}  // namespace

class ApiTest : public ::testing::Test {
 protected:
  void SetUp() override { start({}); }

  void start(api::ApiOptions o) {
    api_.reset();
    deps_.reset();
    manager_.reset();
    store_.reset();
    store_ = std::make_unique<db::RunStore>(tmp_.path());
    runs::RunManager::Options mo;
    mo.workers = 1;
    mo.max_queue = 4;
    manager_ = std::make_unique<runs::RunManager>(*store_, mo);
    manager_->start("test restart");
    deps_ = std::make_unique<api::Deps>(*store_, *manager_, o);
    api_ = std::make_unique<api::Api>(o, api::lab_routes(*deps_));
  }

  http::Response call(const std::string& method, const std::string& target, const std::string& body = "",
                      std::map<std::string, std::string> headers = {}) {
    http::Request req;
    req.method = method;
    req.target = target;
    EXPECT_TRUE(http::parse_target(target, req.path, req.query));
    req.body = body;
    // JSON unless the test says otherwise (an absent Content-Type is spelled "").
    req.content_type = headers.count("Content-Type") ? headers["Content-Type"] : (body.empty() ? "" : "application/json");
    if (headers.count("Host-Count")) req.host_headers = static_cast<unsigned>(std::stoi(headers["Host-Count"]));
    req.host = headers.count("Host") ? headers["Host"] : "127.0.0.1:8080";
    if (headers.count("Version")) req.version = static_cast<unsigned>(std::stoi(headers["Version"]));
    if (headers.count("Authorization")) req.authorization = headers["Authorization"];
    if (headers.count("Origin")) {
      req.origin = headers["Origin"];
      req.has_origin = true;
    }
    std::promise<http::Response> p;
    api_->handle(req, [&p](http::Response r) { p.set_value(std::move(r)); });
    auto f = p.get_future();
    EXPECT_EQ(f.wait_for(10s), std::future_status::ready) << method << " " << target;
    return f.get();
  }
  Json json_of(const http::Response& r) { return Json::parse(r.body); }

  std::int64_t create(const Json& body) {
    auto r = call("POST", "/api/runs", body.dump());
    EXPECT_EQ(r.status, 201u) << r.body;
    return json_of(r)["id"];
  }
  Json wait_done(std::int64_t id) {
    for (int i = 0; i < 1000; ++i) {
      auto d = json_of(call("GET", "/api/runs/" + std::to_string(id)));
      if (db::is_terminal_status(d["status"])) return d;
      std::this_thread::sleep_for(5ms);
    }
    ADD_FAILURE() << "run " << id << " did not finish";
    return {};
  }
  void expect_field(const std::string& body, const std::string& field) {
    auto r = call("POST", "/api/runs", body);
    EXPECT_EQ(r.status, 400u) << body << " -> " << r.body;
    const Json j = json_of(r);
    EXPECT_EQ(j.value("field", "<none>"), field) << body << " -> " << r.body;
    EXPECT_FALSE(j.value("error", "").empty());
  }

  test::TempDb tmp_;
  std::unique_ptr<db::RunStore> store_;
  std::unique_ptr<runs::RunManager> manager_;
  std::unique_ptr<api::Deps> deps_;
  std::unique_ptr<api::Api> api_;
};

TEST_F(ApiTest, SchemasAndPresets) {
  auto c = json_of(call("GET", "/api/controllers"));
  ASSERT_TRUE(c.is_array());
  EXPECT_EQ(c[0]["type"], "open_loop");
  EXPECT_TRUE(c[0]["params"].is_array());
  EXPECT_TRUE(c[0]["defaults"].is_object());
  auto p = json_of(call("GET", "/api/plant"));
  EXPECT_EQ(p["defaults"]["m"], 1.0);
  auto presets = json_of(call("GET", "/api/presets"));
  ASSERT_EQ(presets.size(), 5u);
  EXPECT_EQ(presets[1]["id"], "sine_1hz");
  // A preset is a valid run as it is.
  const auto id = create(presets[1]["experiment"]);
  EXPECT_GT(id, 0);
  auto h = json_of(call("GET", "/api/health"));
  EXPECT_TRUE(h["ok"].get<bool>());
  EXPECT_EQ(json_of(call("GET", "/api/version"))["schema"], db::RunStore::latest_schema_version());
}

TEST_F(ApiTest, RunLifeCycleDetailAndTrace) {
  const auto id = create(small_run());
  const Json d = wait_done(id);
  EXPECT_EQ(d["status"], "completed");
  EXPECT_EQ(d["progress"], 1.0);
  EXPECT_EQ(d["pace"], "fast");
  EXPECT_EQ(d["samples"], 1250);
  EXPECT_EQ(d["config"]["duration"], 0.2);
  EXPECT_EQ(d["config"]["backend"]["plant"]["m"], 1.0) << "canonical config: every default spelled out";
  EXPECT_EQ(d["channels"][0], "t");
  EXPECT_TRUE(d["metrics"]["e_rms"].is_number());
  ASSERT_GE(d["events"].size(), 3u);
  EXPECT_EQ(d["events"].back()["payload"]["status"], "completed") << d["events"].dump();

  auto t = json_of(call("GET", "/api/runs/" + std::to_string(id) + "/trace?channels=x,xd"));
  EXPECT_EQ(t["channels"], Json::array({"t", "x", "xd"}));
  EXPECT_EQ(t["n"], 1250);
  EXPECT_FALSE(t["decimated"].get<bool>());
  EXPECT_DOUBLE_EQ(t["columns"]["t"][0].get<double>(), -0.05);
  t = json_of(call("GET", "/api/runs/" + std::to_string(id) + "/trace?from=0&to=0.1&max_points=50"));
  EXPECT_TRUE(t["decimated"].get<bool>());
  EXPECT_LE(t["n"].get<int>(), 50) << "with one channel per...: n <= max(max_points, 2 + 2C)";
  EXPECT_DOUBLE_EQ(t["columns"]["t"][0].get<double>(), 0.0);
  EXPECT_NEAR(t["columns"]["t"].back().get<double>(), 0.1, 1e-12);
  auto csv = call("GET", "/api/runs/" + std::to_string(id) + "/trace?format=csv&channels=u&to=-0.0498");
  EXPECT_EQ(csv.content_type, "text/csv; charset=utf-8");
  // Five comment lines (run, name, units, config, metrics), the header, two samples.
  EXPECT_EQ(csv.body.rfind("# pealab run " + std::to_string(id) + "\n", 0), 0u);
  EXPECT_NE(csv.body.find("\n# units: t=s u=V\n"), std::string::npos);
  EXPECT_NE(csv.body.find("\nt,u\n"), std::string::npos);
  EXPECT_EQ(std::count(csv.body.begin(), csv.body.end(), '\n'), 8);
  EXPECT_EQ(call("GET", "/api/runs/" + std::to_string(id) + "/trace?format=csv&channels=u&to=-0.0498&meta=false").body.substr(0, 4),
            "t,u\n");
  auto mat = call("GET", "/api/runs/" + std::to_string(id) + "/trace?format=mat&channels=x");
  EXPECT_EQ(mat.status, 200u);
  EXPECT_EQ(mat.body.substr(0, 6), "MATLAB");

  auto bad = call("GET", "/api/runs/" + std::to_string(id) + "/trace?channels=nope");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(json_of(bad)["field"], "channels");
  EXPECT_EQ(json_of(call("GET", "/api/runs/" + std::to_string(id) + "/trace?max_points=1"))["field"], "max_points");
  EXPECT_EQ(json_of(call("GET", "/api/runs/" + std::to_string(id) + "/trace?from=abc"))["field"], "from");
  EXPECT_EQ(json_of(call("GET", "/api/runs/" + std::to_string(id) + "/trace?format=xls"))["field"], "format");

  EXPECT_EQ(call("DELETE", "/api/runs/" + std::to_string(id)).status, 204u);
  EXPECT_EQ(call("GET", "/api/runs/" + std::to_string(id)).status, 404u);
  EXPECT_EQ(call("DELETE", "/api/runs/" + std::to_string(id)).status, 404u);
}

TEST_F(ApiTest, BadConfigsNameTheField) {
  expect_field(R"({"duration": NaN})", "duration");
  expect_field(R"({"duration": -1})", "duration");
  expect_field(R"({"duration": 1e400})", "duration");
  expect_field(R"({"duration": 1e5, "dt": 1e-6})", "duration");  // duration x rate beyond the limit
  expect_field(R"({"duration": "5"})", "duration");
  expect_field(R"({"reference": {"type": "sine", "frequency": Infinity}})", "reference.frequency");
  expect_field(R"({"controller": {"type": "pid_dobb"}})", "controller.type");
  expect_field(R"({"controler": {}})", "controler");
  expect_field(R"({"backend": {"plant": {"m": -1}}})", "backend.plant.m");
  expect_field(R"({"seed": 1.5})", "seed");
  expect_field(R"({"pace": "slow"})", "pace");
  expect_field(R"({"disturbances": [{"time": 1, "amplitude": 1}, {"typo": 2}]})", "disturbances[1].typo");
  auto r = call("POST", "/api/runs", "[1, 2]");
  EXPECT_EQ(r.status, 400u);
  r = call("POST", "/api/runs", "{not json");
  EXPECT_EQ(r.status, 400u);
  EXPECT_FALSE(json_of(r).contains("field"));
}

TEST_F(ApiTest, ListFiltersAndValidatesItsQuery) {
  const auto a = create(small_run(0.05));
  Json b_cfg = small_run(0.05);
  b_cfg["name"] = "Second Sine";
  const auto b = create(b_cfg);
  wait_done(a);
  wait_done(b);
  auto page = json_of(call("GET", "/api/runs?q=second"));
  ASSERT_EQ(page["total"], 1);
  EXPECT_EQ(page["runs"][0]["id"], b);
  page = json_of(call("GET", "/api/runs?limit=1&sort=created_at"));
  EXPECT_EQ(page["total"], 2);
  EXPECT_EQ(page["runs"].size(), 1u);
  EXPECT_EQ(page["runs"][0]["id"], a);
  EXPECT_EQ(json_of(call("GET", "/api/runs?limit=0"))["field"], "limit");
  EXPECT_EQ(json_of(call("GET", "/api/runs?limit=501"))["field"], "limit");
  EXPECT_EQ(json_of(call("GET", "/api/runs?sort=-speed"))["field"], "sort");
  EXPECT_EQ(json_of(call("GET", "/api/runs?status=done"))["field"], "status");
  EXPECT_EQ(call("GET", "/api/runs/abc").status, 404u);
  EXPECT_EQ(call("GET", "/api/runs/0").status, 404u);
  EXPECT_EQ(call("PUT", "/api/runs").status, 405u);
  EXPECT_EQ(call("GET", "/api/nothing").status, 404u);
}

TEST_F(ApiTest, QueueLimitIs503) {
  // One worker busy with a realtime run; the queue holds 4.
  Json rt = small_run(5.0);
  rt["pace"] = "realtime";
  const auto running = create(rt);
  for (int i = 0; i < 200 && json_of(call("GET", "/api/runs/" + std::to_string(running)))["status"] != "running"; ++i)
    std::this_thread::sleep_for(5ms);
  for (int i = 0; i < 4; ++i) create(small_run());
  auto r = call("POST", "/api/runs", small_run().dump());
  EXPECT_EQ(r.status, 503u) << r.body;
  EXPECT_EQ(json_of(call("GET", "/api/health"))["queued"], 4);
  // Stopping a queued run ends it at once; the running one stops at its next chunk.
  EXPECT_EQ(json_of(call("POST", "/api/runs/" + std::to_string(running + 1) + "/stop"))["status"], "stopped");
  EXPECT_EQ(call("DELETE", "/api/runs/" + std::to_string(running)).status, 409u);
  auto s = call("POST", "/api/runs/" + std::to_string(running) + "/stop");
  EXPECT_EQ(s.status, 202u);
  EXPECT_EQ(wait_done(running)["status"], "stopped");
  EXPECT_EQ(call("POST", "/api/runs/" + std::to_string(running) + "/stop").status, 409u);
  EXPECT_EQ(call("POST", "/api/runs/99999/stop").status, 404u);
}

TEST_F(ApiTest, LiveTuningIsValidatedAppliedAndStored) {
  Json rt = small_run(3.0);
  rt["pace"] = "realtime";
  const auto id = create(rt);
  const std::string base = "/api/runs/" + std::to_string(id);
  for (int i = 0; i < 200 && json_of(call("GET", base))["status"] != "running"; ++i) std::this_thread::sleep_for(5ms);
  auto bad = call("PATCH", base + "/params", R"({"k": -3})");
  EXPECT_EQ(bad.status, 400u);
  EXPECT_EQ(json_of(bad)["field"], "k");
  EXPECT_EQ(json_of(call("PATCH", base + "/params", R"({"kk": 1})"))["field"], "kk");
  EXPECT_EQ(call("PATCH", base + "/params", R"({"k": NaN})").status, 400u);
  EXPECT_EQ(call("PATCH", base + "/params", "{}").status, 400u);
  auto ok = call("PATCH", base + "/params", R"({"k": 31000})");
  ASSERT_EQ(ok.status, 200u) << ok.body;
  const Json applied = json_of(ok);
  EXPECT_EQ(applied["applied"]["k"], 31000.0);
  const double t = applied["t"];
  EXPECT_GE(t, -0.05);
  // Stored before the answer: the run detail already has it, with the run time.
  bool found = false;
  const Json detail = json_of(call("GET", base));
  for (const auto& e : detail["events"])
    if (e["kind"] == "param") {
      found = true;
      EXPECT_EQ(e["payload"]["name"], "k");
      EXPECT_EQ(e["payload"]["value"], 31000.0);
      EXPECT_EQ(e["payload"]["old"], 30515.0);
      EXPECT_DOUBLE_EQ(e["t"].get<double>(), t);
    }
  EXPECT_TRUE(found) << detail["events"].dump();
  call("POST", base + "/stop");
  wait_done(id);
  EXPECT_EQ(call("PATCH", base + "/params", R"({"k": 31000})").status, 409u);
  EXPECT_EQ(call("PATCH", "/api/runs/424242/params", R"({"k": 31000})").status, 404u);
}

TEST_F(ApiTest, CompareLaysOutTable2) {
  const auto a = create(small_run(0.1));
  const auto b = create(small_run(0.2));
  wait_done(a);
  wait_done(b);
  auto c = json_of(call("GET", "/api/compare?ids=" + std::to_string(a) + "," + std::to_string(b) + "&max_points=100"));
  ASSERT_EQ(c["runs"].size(), 2u);
  EXPECT_FALSE(c["runs"][0].contains("events"));
  EXPECT_EQ(c["table"]["rows"][1]["metric"], "e_rms");
  EXPECT_TRUE(c["table"]["rows"][1]["values"][std::to_string(b)].is_number());
  const auto& tr = c["traces"][std::to_string(a)];
  EXPECT_EQ(tr["channels"], Json::array({"t", "xd", "x", "e", "u"}));
  EXPECT_LE(tr["n"].get<int>(), 100);
  EXPECT_EQ(json_of(call("GET", "/api/compare"))["field"], "ids");
  EXPECT_EQ(json_of(call("GET", "/api/compare?ids=1,x"))["field"], "ids");
  EXPECT_EQ(call("GET", "/api/compare?ids=" + std::to_string(a) + ",9999").status, 404u);
}

TEST_F(ApiTest, TokenAndOriginGuardMutatingRequests) {
  api::ApiOptions o;
  o.token = kToken;
  o.allow_origins = {"http://localhost:5173"};
  start(o);
  EXPECT_EQ(call("POST", "/api/runs", small_run().dump()).status, 401u);
  EXPECT_EQ(call("POST", "/api/runs", small_run().dump(), {{"Authorization", "Bearer wrong-token-of-some-size"}}).status, 401u);
  EXPECT_EQ(call("POST", "/api/runs", small_run().dump(), {{"Authorization", std::string("Bearer ") + kToken}}).status, 201u);
  EXPECT_EQ(call("GET", "/api/runs").status, 200u) << "GETs of data are open";
  EXPECT_EQ(call("DELETE", "/api/runs/1").status, 401u);
  const std::map<std::string, std::string> evil{{"Authorization", std::string("Bearer ") + kToken}, {"Origin", "http://evil.example"}};
  EXPECT_EQ(call("POST", "/api/runs", small_run().dump(), evil).status, 403u);
  const std::map<std::string, std::string> same{{"Authorization", std::string("Bearer ") + kToken}, {"Origin", "http://127.0.0.1:8080"}};
  EXPECT_EQ(call("POST", "/api/runs", small_run().dump(), same).status, 201u);
  const std::map<std::string, std::string> dev{{"Authorization", std::string("Bearer ") + kToken}, {"Origin", "http://localhost:5173"}};
  auto r = call("POST", "/api/runs", small_run().dump(), dev);
  EXPECT_EQ(r.status, 201u);
  bool cors = false;
  for (auto& [k, v] : r.headers) cors = cors || (k == "Access-Control-Allow-Origin" && v == "http://localhost:5173");
  EXPECT_TRUE(cors);

  // The WebSocket check: token (header or ?token=), then Origin, then the run.
  auto ws = [&](const std::string& target, const std::string& origin, const std::string& auth) {
    http::Request req;
    req.target = target;
    http::parse_target(target, req.path, req.query);
    req.host = "127.0.0.1:8080";
    req.authorization = auth;
    req.has_origin = !origin.empty();
    req.origin = origin;
    auto opening = api_->open_stream(req);
    return opening.refusal ? opening.refusal->status : 101u;
  };
  EXPECT_EQ(ws("/api/runs/1/stream", "", ""), 401u);
  EXPECT_EQ(ws("/api/runs/1/stream?token=" + std::string(kToken), "", ""), 101u);
  EXPECT_EQ(ws("/api/runs/1/stream", "", std::string("Bearer ") + kToken), 101u);
  EXPECT_EQ(ws("/api/runs/1/stream?token=" + std::string(kToken), "http://evil.example", ""), 403u);
  EXPECT_EQ(ws("/api/runs/1/stream?token=" + std::string(kToken), "http://127.0.0.1:8080", ""), 101u);
  EXPECT_EQ(ws("/api/runs/999/stream?token=" + std::string(kToken), "", ""), 404u);
  EXPECT_EQ(ws("/api/runs/1/trace?token=" + std::string(kToken), "", ""), 404u);
}

TEST_F(ApiTest, BodiesMustBeJsonAndHostSingle) {
  const std::string body = R"({"duration": 0.1, "settle": 0.0})";
  for (const char* type : {"", "text/plain", "application/x-www-form-urlencoded", "application/jsonp"}) {
    auto r = call("POST", "/api/runs", body, {{"Content-Type", type}});
    EXPECT_EQ(r.status, 415u) << type;
    EXPECT_EQ(json_of(r)["field"], "Content-Type");
  }
  EXPECT_EQ(call("POST", "/api/runs", body, {{"Content-Type", "application/json; charset=UTF-8"}}).status, 201u);
  EXPECT_EQ(call("PATCH", "/api/runs/1/params", R"({"k": 1})", {{"Content-Type", "text/plain"}}).status, 415u);
  auto r = call("GET", "/api/health", "", {{"Host-Count", "2"}});
  EXPECT_EQ(r.status, 400u);
  EXPECT_EQ(json_of(r)["field"], "Host");
  // Lanes: answers from memory inline, traces on the large-answer pool, the rest on the database pool.
  http::Request q;
  q.path = "/api/health";
  EXPECT_EQ(api_->lane(q), http::Lane::kInline);
  q.path = "/api/runs/1/trace";
  EXPECT_EQ(api_->lane(q), http::Lane::kHeavy);
  q.path = "/api/runs/1";
  EXPECT_EQ(api_->lane(q), http::Lane::kLight);
  q.path = "/index.html";
  EXPECT_EQ(api_->lane(q), http::Lane::kInline);
}

TEST_F(ApiTest, HostHeaderMustNameThisServer) {
  api::ApiOptions o;
  o.allow_origins = {"http://localhost:5173", "https://Lab.Example.org:8443/"};
  o.allow_hosts = {"10.0.0.7", "::1"};
  start(o);
  for (const char* h : {"127.0.0.1:8080", "localhost:8080", "LOCALHOST", "[::1]:8080", "localhost.", "10.0.0.7:9",
                        "lab.example.org", "lab.example.org:8443"}) {
    EXPECT_EQ(call("GET", "/api/health", "", {{"Host", h}}).status, 200u) << h;
  }
  // DNS rebinding: evil.example resolved to 127.0.0.1; the browser sends its own name.
  const std::map<std::string, std::string> evil{{"Host", "evil.example:8080"}, {"Origin", "http://evil.example:8080"}};
  auto r = call("POST", "/api/runs", small_run().dump(), evil);
  EXPECT_EQ(r.status, 421u) << r.body;
  EXPECT_NE(json_of(r)["error"].get<std::string>().find("evil.example"), std::string::npos);
  EXPECT_EQ(call("GET", "/api/runs", "", {{"Host", "evil.example"}}).status, 421u);
  EXPECT_EQ(call("GET", "/", "", {{"Host", "evil.example"}}).status, 421u) << "static files too";
  EXPECT_EQ(call("OPTIONS", "/api/runs", "", {{"Host", "evil.example"}}).status, 421u);
  for (const char* h : {"127.0.0.1.evil.example", "localhost:80x", "[::1", "127.0.0.1 :80", "a@127.0.0.1"})
    EXPECT_EQ(call("GET", "/api/health", "", {{"Host", h}}).status, 421u) << h;
  EXPECT_EQ(call("GET", "/api/health", "", {{"Host", ""}}).status, 400u) << "HTTP/1.1 needs a Host";
  EXPECT_EQ(call("GET", "/api/health", "", {{"Host", ""}, {"Version", "10"}}).status, 200u) << "HTTP/1.0 has none";

  http::Request ws;
  ws.target = ws.path = "/api/runs/1/stream";
  ws.host = "evil.example:8080";
  auto opening = api_->open_stream(ws);
  ASSERT_TRUE(opening.refusal);
  EXPECT_EQ(opening.refusal->status, 421u);
}

TEST_F(ApiTest, TraceWindowFromAfterToIs400NamingTo) {
  const auto id = create(small_run());
  wait_done(id);
  const auto path = "/api/runs/" + std::to_string(id);
  auto r = call("GET", path + "/trace?from=5&to=1");
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_EQ(json_of(r)["field"], "to");
  r = call("GET", "/api/compare?ids=" + std::to_string(id) + "&from=3&to=1");
  EXPECT_EQ(r.status, 400u) << r.body;
  EXPECT_EQ(json_of(r)["field"], "to");
  EXPECT_EQ(call("GET", path + "/trace?from=0.1&to=0.1").status, 200u) << "from == to is a window";
}

// A full trace read as JSON (and CSV) gives back the stored doubles bit for bit, in the shape
// api.md documents; the answer is large enough to be formatted in pieces, and built on a pool
// thread (as the server does) it is the same text.
TEST_F(ApiTest, FullTraceRoundTripsTheStoredSamplesBitForBit) {
  const auto id = create(small_run(4.0));  // 4.05 s at 5 kHz: 20,250 rows x 4 channels
  ASSERT_EQ(wait_done(id)["status"], "completed");
  const std::string path = "/api/runs/" + std::to_string(id) + "/trace?channels=t,xd,x,u";
  const auto r = call("GET", path);
  ASSERT_EQ(r.status, 200u) << r.body.substr(0, 200);
  const Json doc = json_of(r);
  EXPECT_EQ(doc["id"], id);
  EXPECT_EQ(doc["channels"], Json({"t", "xd", "x", "u"}));
  EXPECT_EQ(doc["decimated"], false);
  const auto stored = store_->load_channels(id, {"t", "xd", "x", "u"});
  ASSERT_EQ(stored.size(), 4u);
  ASSERT_EQ(doc["n"], stored[0].samples.size());
  ASSERT_GT(stored[0].samples.size() * 4, 65'536u) << "large enough for the pieces";
  for (const auto& c : stored) {
    const Json& col = doc["columns"][c.name];
    ASSERT_EQ(col.size(), c.samples.size()) << c.name;
    for (std::size_t k = 0; k < c.samples.size(); ++k) {
      const double v = c.samples[k];
      ASSERT_TRUE(std::isfinite(v)) << c.name << "[" << k << "]";
      if (v == 0 && std::signbit(v)) {  // "-0", which a JSON parser may read as the integer 0
        ASSERT_EQ(col[k].get<double>(), 0.0);
        continue;
      }
      ASSERT_EQ(std::bit_cast<std::uint64_t>(col[k].get<double>()), std::bit_cast<std::uint64_t>(v))
          << c.name << "[" << k << "] " << col[k].dump();
    }
  }
  // On a pool of two threads (the helper formats pieces too): the same bytes.
  http::WorkPool pool("test", 2, 8);
  std::promise<std::pair<std::string, std::string>> on_pool;
  ASSERT_TRUE(pool.post([&] { on_pool.set_value({call("GET", path).body, call("GET", path + "&format=csv").body}); }));
  const auto [json_text, csv_text] = on_pool.get_future().get();
  EXPECT_EQ(json_text, r.body);
  EXPECT_EQ(csv_text, call("GET", path + "&format=csv").body);
  // CSV: after the comment lines and the header, one row per sample, the same doubles.
  std::istringstream in(csv_text);
  std::string line;
  while (std::getline(in, line) && line.rfind('#', 0) == 0) {
  }
  EXPECT_EQ(line, "t,xd,x,u");
  std::size_t row = 0;
  for (; std::getline(in, line); ++row) {
    std::istringstream cells(line);
    std::string cell;
    for (const auto& c : stored) {
      ASSERT_TRUE(std::getline(cells, cell, ',')) << line;
      ASSERT_EQ(std::bit_cast<std::uint64_t>(std::strtod(cell.c_str(), nullptr)), std::bit_cast<std::uint64_t>(c.samples[row]))
          << c.name << "[" << row << "] " << cell;
    }
  }
  EXPECT_EQ(row, stored[0].samples.size());
}

TEST_F(ApiTest, LargeTraceAnswersAreCappedAndRationed) {
  api::ApiOptions o;
  o.max_response_values = 3000;  // a 0.25 s run at 5 kHz has 1250 rows x 7+ channels
  start(o);
  const auto id = create(small_run());
  wait_done(id);
  const auto path = "/api/runs/" + std::to_string(id) + "/trace";
  for (const char* q : {"", "?format=csv", "?format=mat", "?channels=x,u"}) {
    auto r = call("GET", path + q);
    EXPECT_EQ(r.status, 413u) << q << " " << r.body;
    EXPECT_NE(json_of(r)["error"].get<std::string>().find("max_points"), std::string::npos) << r.body;
  }
  EXPECT_EQ(call("GET", path + "?channels=x").status, 200u) << "2 x 1250 fits";
  EXPECT_EQ(call("GET", path + "?from=0&to=0.05").status, 200u);
  auto r = call("GET", path + "?max_points=200");
  EXPECT_EQ(r.status, 200u) << r.body;
  EXPECT_TRUE(json_of(r)["decimated"].get<bool>());
  // compare: all traces together (here 2 x 5 channels x 1250 rows with max_points=2000).
  const auto id2 = create(small_run());
  wait_done(id2);
  const auto ids = std::to_string(id) + "," + std::to_string(id2);
  EXPECT_EQ(call("GET", "/api/compare?ids=" + ids + "&max_points=5000").status, 413u);
  EXPECT_EQ(call("GET", "/api/compare?ids=" + ids + "&max_points=100").status, 200u);

  // Rationing: with no slot for large answers, a large one waits (503 + Retry-After), a small one not.
  o.large_response_values = 1000;
  o.max_large_responses = 0;
  start(o);
  r = call("GET", path + "?channels=x");
  EXPECT_EQ(r.status, 503u) << r.body;
  bool retry = false;
  for (auto& [k, v] : r.headers) retry = retry || k == "Retry-After";
  EXPECT_TRUE(retry);
  EXPECT_EQ(call("GET", "/api/compare?ids=" + ids + "&max_points=100").status, 503u);
  EXPECT_EQ(call("GET", path + "?channels=x&to=0").status, 200u) << "a small window needs no slot";
  // One slot: taken and given back by each answer in turn.
  o.max_large_responses = 1;
  start(o);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(call("GET", path + "?channels=x").status, 200u);
  EXPECT_EQ(call("GET", "/api/compare?ids=" + ids + "&max_points=100").status, 200u);
}

TEST_F(ApiTest, StaticFilesAndPreflight) {
  EXPECT_EQ(call("GET", "/../../etc/passwd").status, 404u);
  EXPECT_EQ(call("POST", "/index.html").status, 405u);
  EXPECT_EQ(call("OPTIONS", "/api/runs").status, 204u);
  EXPECT_EQ(call("GET", "/api/runs/1/stream").status, 426u);
}

// Tags, a note and the list's filters, as a hostile client would send them: each refusal is a
// 400 naming the field, and nothing is stored by a refused PATCH.
TEST_F(ApiTest, TagsNotesAndFiltersAreCheckedAndFindRuns) {
  const auto a = create(small_run(0.05));
  Json b_cfg = small_run(0.05);
  b_cfg["controller"] = {{"type", "pid_dob"}, {"preset", "tuned"}};
  const auto b = create(b_cfg);
  wait_done(a);
  const Json bd = wait_done(b);
  EXPECT_EQ(bd["preset"], "tuned");  // provenance read back from the detail
  const std::string pa = "/api/runs/" + std::to_string(a);

  auto ok = call("PATCH", pa, R"({"tags": ["baseline", "lab 1", "baseline"], "note": "first try\n\twith tabs"})");
  ASSERT_EQ(ok.status, 200u) << ok.body;
  EXPECT_EQ(json_of(ok)["tags"], Json::array({"baseline", "lab 1"}));
  EXPECT_EQ(json_of(ok)["note"], "first try\n\twith tabs");
  EXPECT_EQ(json_of(call("GET", pa))["tags"], Json::array({"baseline", "lab 1"}));

  const auto field_of = [&](const std::string& method, const std::string& target, const std::string& body = "") {
    auto r = call(method, target, body);
    EXPECT_EQ(r.status, 400u) << target << " " << body << " -> " << r.body;
    EXPECT_FALSE(json_of(r).value("error", "").empty());
    return json_of(r).value("field", "<none>");
  };
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": ["ok", ""]})"), "tags[1]");
  EXPECT_EQ(field_of("PATCH", pa, Json{{"tags", {std::string(65, 'x')}}}.dump()), "tags[0]");
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": ["a,b"]})"), "tags[0]");
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": ["bell\u0007"]})"), "tags[0]");
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": [" padded"]})"), "tags[0]");
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": [3]})"), "tags[0]");
  EXPECT_EQ(field_of("PATCH", pa, R"({"tags": "baseline"})"), "tags");
  Json many = Json::array();
  for (std::size_t i = 0; i <= db::kMaxTags; ++i) many.push_back("t" + std::to_string(i));
  EXPECT_EQ(field_of("PATCH", pa, Json{{"tags", many}}.dump()), "tags");
  EXPECT_EQ(field_of("PATCH", pa, Json{{"note", std::string(db::kMaxNoteLength + 1, 'n')}}.dump()), "note");
  EXPECT_EQ(field_of("PATCH", pa, R"({"note": "esc \u001b[31m"})"), "note");
  EXPECT_EQ(field_of("PATCH", pa, R"({"note": null})"), "note");
  EXPECT_EQ(field_of("PATCH", pa, R"({"notes": "typo"})"), "notes");
  EXPECT_EQ(field_of("PATCH", pa, "{}"), "<none>");
  EXPECT_EQ(call("PATCH", pa, "[1]").status, 400u);
  EXPECT_EQ(call("PATCH", pa, "{\"note\": ").status, 400u);
  EXPECT_EQ(call("PATCH", "/api/runs/424242", R"({"note": "nobody"})").status, 404u);
  // A refused PATCH stored nothing; a note at the limit is kept whole.
  EXPECT_EQ(json_of(call("GET", pa))["note"], "first try\n\twith tabs");
  EXPECT_EQ(call("PATCH", pa, Json{{"note", std::string(db::kMaxNoteLength, 'n')}}.dump()).status, 200u);
  EXPECT_EQ(json_of(call("GET", pa))["note"].get<std::string>().size(), db::kMaxNoteLength);

  // Filters: by tag, by metric, by parameter, by config field.
  const auto ids = [&](const std::string& query) {
    auto r = call("GET", "/api/runs?" + query);
    EXPECT_EQ(r.status, 200u) << query << " -> " << r.body;
    const Json page = json_of(r);  // held: the loop must not range over a temporary
    std::vector<std::int64_t> out;
    for (const auto& run : page["runs"]) out.push_back(run["id"]);
    return out;
  };
  using V = std::vector<std::int64_t>;
  EXPECT_EQ(ids("tag=baseline"), V{a});
  EXPECT_EQ(ids("tag=baseline,lab%201"), V{a});
  EXPECT_EQ(ids("tag=baseline,nowhere"), V{});
  EXPECT_EQ(ids("where=metrics.e_rms%3E0&sort=created_at"), (V{a, b}));
  EXPECT_EQ(ids("where=config.controller.type=pid_dob"), V{b});
  EXPECT_EQ(ids("where=metrics.e_rms%3C0"), V{});
  const double kp = bd["config"]["controller"]["params"]["kp"];
  EXPECT_EQ(ids("where=params.kp%3E%3D" + std::to_string(kp * 0.999) + ",metrics.diagnostics.samples%3E0"), V{b});

  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms~1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=bogus.x%3C1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3Cabc"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3C"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=%3C1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms!1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3D%3D1"), "where");  // not a 500
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3D%3E1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3C%3C1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.e_rms%3Cinf"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.x');DROP%20TABLE%20runs;--%3C1"), "where");
  // Unknown names are refused, naming what is known, instead of silently matching nothing.
  auto unknown = call("GET", "/api/runs?where=metrics.erms%3C1");
  EXPECT_EQ(json_of(unknown)["field"], "where");
  EXPECT_NE(json_of(unknown)["error"].get<std::string>().find("e_rms"), std::string::npos) << unknown.body;
  EXPECT_EQ(field_of("GET", "/api/runs?where=metrics.diagnostics.warnings=x"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=params.kpp%3E1"), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?where=config.refrence.frequency=1"), "where");
  std::string nine = "where=";
  for (int i = 0; i < 9; ++i) nine += (i ? "," : "") + std::string("metrics.e_rms%3E0");
  EXPECT_EQ(field_of("GET", "/api/runs?" + nine), "where");
  EXPECT_EQ(field_of("GET", "/api/runs?tag=a,b,c,d,e"), "tag");
  EXPECT_EQ(field_of("GET", "/api/runs?tag=a%07"), "tag");
  EXPECT_EQ(ids("sort=created_at").size(), 2u);  // nothing was dropped by any of the above

  // Compare: metrics only for more runs than traces allow.
  const std::string both = std::to_string(a) + "," + std::to_string(b);
  auto m = call("GET", "/api/compare?traces=false&ids=" + both);
  ASSERT_EQ(m.status, 200u) << m.body;
  EXPECT_EQ(json_of(m)["traces"], Json::object());
  EXPECT_EQ(json_of(m)["runs"][1]["preset"], "tuned");
  EXPECT_EQ(field_of("GET", "/api/compare?traces=maybe&ids=" + both), "traces");
  std::string too_many;
  for (std::size_t i = 1; i <= api::ApiOptions{}.max_compare + 1; ++i) too_many += (i > 1 ? "," : "") + std::to_string(i);
  EXPECT_EQ(field_of("GET", "/api/compare?ids=" + too_many), "ids");
}

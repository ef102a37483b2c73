// A controller added as one source file (test_only_controller.cpp, linked only into this test)
// appears in every layer that lists controllers: nothing else names it.
#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <thread>

#include "api/api.hpp"
#include "api/routes.hpp"
#include "db/temp_db.hpp"
#include "experiment/paper_suite.hpp"
#include "experiment/tuning.hpp"
#include "json/experiment_json.hpp"
#include "json/experiment_schema.hpp"

using namespace pealab;
using Json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

class Layers : public ::testing::Test {
 protected:
  void SetUp() override {
    store_ = std::make_unique<db::RunStore>(tmp_.path());
    runs::RunManager::Options mo;
    mo.workers = 1;
    manager_ = std::make_unique<runs::RunManager>(*store_, mo);
    manager_->start("test");
    deps_ = std::make_unique<api::Deps>(*store_, *manager_, api::ApiOptions{});
    api_ = std::make_unique<api::Api>(api::ApiOptions{}, api::lab_routes(*deps_));
  }
  http::Response call(const std::string& method, const std::string& target, const std::string& body = "") {
    http::Request req;
    req.method = method;
    req.target = target;
    EXPECT_TRUE(http::parse_target(target, req.path, req.query));
    req.body = body;
    req.content_type = body.empty() ? "" : "application/json";  // what every client sends
    req.host = "127.0.0.1:8080";
    std::promise<http::Response> p;
    api_->handle(req, [&p](http::Response r) { p.set_value(std::move(r)); });
    auto f = p.get_future();
    EXPECT_EQ(f.wait_for(10s), std::future_status::ready);
    return f.get();
  }
  Json get(const std::string& target) { return Json::parse(call("GET", target).body); }

  test::TempDb tmp_;
  std::unique_ptr<db::RunStore> store_;
  std::unique_ptr<runs::RunManager> manager_;
  std::unique_ptr<api::Deps> deps_;
  std::unique_ptr<api::Api> api_;
};

Json run_json(double duration, const char* pace = "fast") {
  return {{"name", "layers"}, {"duration", duration}, {"settle", 0.05}, {"pace", pace},
          {"controller", {{"type", "test_gain"}, {"params", {{"gain", 0.3}}}}}};
}

}  // namespace

TEST(RegistryLayers, RegistersCleanlyInTheCore) {
  EXPECT_TRUE(registration_errors().empty()) << registration_errors().front();
  const auto* d = find_controller("test_gain");
  ASSERT_NE(d, nullptr);
  // Listed after the built-ins (Table 2's controllers first, then pealab's own: orders < 50),
  // before plugins (100).
  std::vector<std::string_view> order;
  for (const auto& c : controller_registry()) order.push_back(c.type);
  ASSERT_GE(order.size(), 5u);
  EXPECT_EQ(order[0], "open_loop");
  const auto& reg = controller_registry();
  std::size_t at = 0;
  while (at < reg.size() && reg[at].type != "test_gain") ++at;
  ASSERT_LT(at, reg.size());
  for (std::size_t i = 0; i < reg.size(); ++i)
    EXPECT_EQ(reg[i].order < 50, i < at) << reg[i].type;
}

TEST(RegistryLayers, JsonEdgeAndCliParseAndCheckIt) {
  auto cfg = json::parse_experiment({{"controller", {{"type", "test_gain"}, {"params", {{"gain", 0.3}}}}}});
  EXPECT_EQ(cfg.controller.params[0], 0.3);
  // Its own cross-field rule, from its descriptor, at the JSON edge (what `pealab run` uses).
  try {
    json::parse_experiment({{"controller", {{"type", "test_gain"}, {"params", {{"lo", 5.0}, {"hi", 4.0}}}}}});
    FAIL() << "lo > hi accepted";
  } catch (const json::ConfigError& e) {
    EXPECT_EQ(e.field(), "controller.params.hi");
  }
  // And in the constructor path (create_controller), which every run goes through.
  ExperimentConfig bad;
  bad.controller = {"test_gain", {0.1, 0.0, 5.0, 4.0}};
  EXPECT_THROW(Experiment{bad}, std::invalid_argument);
}

TEST(RegistryLayers, TuningSearchesItsSpace) {
  ASSERT_EQ(tuning_space("test_gain").size(), 1u);
  const auto r = tune("test_gain", 2, 1, [](const std::vector<std::vector<double>>& cands) {
    std::vector<double> c;
    for (const auto& p : cands) c.push_back(p[0]);  // cost = gain: a cheap stand-in objective
    return c;
  });
  EXPECT_EQ(r.evaluations, 2);
}

TEST(RegistryLayers, SuiteLabelsComeFromTheRegistry) {
  const auto* d = find_controller("test_gain");
  EXPECT_EQ(d->label, "Test gain");
}

TEST_F(Layers, ApiListsItWithEverythingTheDashboardNeeds) {
  const Json list = get("/api/controllers");
  const auto it = std::find_if(list.begin(), list.end(), [](const Json& c) { return c["type"] == "test_gain"; });
  ASSERT_NE(it, list.end());
  const Json& c = *it;
  EXPECT_EQ(c["label"], "Test gain");                         // runs table, compare view, suite
  EXPECT_EQ(c["params"].size(), 4u);                          // New-experiment form, live tuning
  EXPECT_EQ(c["signals"][0]["group"], "u");                   // live charts
  EXPECT_EQ(c["presets"]["soft"]["gain"], 0.05);              // presets
  EXPECT_EQ(c["tuning"][0]["name"], "gain");                  // tuning
  EXPECT_TRUE(c["plugin"].is_null());
  // The chart group it names is one the server serves.
  const Json schema = get("/api/schema");
  bool group = false;
  for (const auto& g : schema["chart_groups"]) group = group || g["key"] == "u";
  EXPECT_TRUE(group);
  // The OpenAPI Experiment component is generated and lists it, its params typed from its schema.
  const Json doc = get("/api/openapi.json");
  const Json variants = doc["components"]["schemas"]["Experiment"]["properties"]["controller"]["oneOf"];
  const Json* mine = nullptr;
  for (const auto& v : variants)
    if (v["properties"]["type"]["enum"] == Json::array({"test_gain"})) mine = &v;
  ASSERT_NE(mine, nullptr) << variants.dump();
  const Json& params = (*mine)["properties"]["params"];
  EXPECT_EQ(params["additionalProperties"], false);
  for (const auto& p : controller_registry()) {
    if (p.type != "test_gain") continue;
    for (const auto& spec : p.schema) {
      const Json& ps = params["properties"][std::string(spec.name)];
      EXPECT_EQ(ps["minimum"], spec.min) << spec.name;
      EXPECT_EQ(ps["maximum"], spec.max) << spec.name;
    }
  }
}

TEST_F(Layers, RunsRecordItsSignalsAndLiveTuningChecksItsRule) {
  auto r = call("POST", "/api/runs", run_json(3.0, "realtime").dump());
  ASSERT_EQ(r.status, 201u) << r.body;
  const auto id = Json::parse(r.body)["id"].get<std::int64_t>();
  const std::string base = "/api/runs/" + std::to_string(id);
  for (int i = 0; i < 400 && get(base)["status"] != "running"; ++i) std::this_thread::sleep_for(5ms);
  auto bad = call("PATCH", base + "/params", R"({"hi": -5})");
  EXPECT_EQ(bad.status, 400u) << bad.body;
  EXPECT_EQ(Json::parse(bad.body)["field"], "hi");
  auto ok = call("PATCH", base + "/params", R"({"gain": 0.25})");
  EXPECT_EQ(ok.status, 200u) << ok.body;
  call("POST", base + "/stop");
  Json d;
  for (int i = 0; i < 1000; ++i) {
    d = get(base);
    if (db::is_terminal_status(d["status"])) break;
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(d["status"], "stopped");
  EXPECT_EQ(d["channels"].back(), "u_p");
}

TEST_F(Layers, PidDobRefusesUMaxBelowUMinLive) {  // issue 9's symptom
  Json body = {{"name", "u_max"}, {"duration", 3.0}, {"settle", 0.05}, {"pace", "realtime"},
               {"controller", {{"type", "pid_dob"}}}};
  auto r = call("POST", "/api/runs", body.dump());
  ASSERT_EQ(r.status, 201u);
  const std::string base = "/api/runs/" + Json::parse(r.body)["id"].dump();
  for (int i = 0; i < 400 && get(base)["status"] != "running"; ++i) std::this_thread::sleep_for(5ms);
  auto bad = call("PATCH", base + "/params", R"({"u_max": -1})");
  EXPECT_EQ(bad.status, 400u) << bad.body;
  EXPECT_EQ(Json::parse(bad.body)["field"], "u_max");
  call("POST", base + "/stop");
}

TEST_F(Layers, ExperimentFieldsAreOneTable) {
  const Json s = get("/api/schema");
  // Every default the form shows is what the parser fills in, field by field.
  const Json d = s["default_experiment"];
  for (const auto& f : s["general"]) EXPECT_EQ(d[f["name"].get<std::string>()], f["default"]) << f["name"];
  for (const auto& f : s["limits"]) EXPECT_EQ(d["limits"][f["name"].get<std::string>()], f["default"]) << f["name"];
  EXPECT_EQ(d["controller"]["type"], s["default_controller"]);
  EXPECT_EQ(s["default_controller"], ControllerConfig{}.type);
  for (const auto& r : s["references"]) {
    if (!r["form"].get<bool>()) continue;
    Json ref_in = {{"type", r["type"]}};
    if (r["type"] == "multisine") ref_in["tones"] = s["suggested"]["tones"];  // an array: no default
    const auto cfg = json::parse_experiment({{"reference", ref_in}});
    const Json ref = json::to_json(cfg)["reference"];
    for (const auto& f : r["fields"]) EXPECT_EQ(ref[f["name"].get<std::string>()], f["default"]) << r["type"] << "." << f["name"];
  }
  // The chirp's f0 that used to disagree (1 Hz in core, 0.1 Hz at the JSON edge): one value now.
  EXPECT_EQ(json::field(json::reference_spec("chirp")->fields, "f0").def, ReferenceConfig{}.frequency);
  // Ranges too: the parser refuses just beyond the served maximum, naming the field.
  for (const auto& f : s["general"]) {
    if (f["integer"].get<bool>()) continue;
    try {
      json::parse_experiment({{f["name"].get<std::string>(), f["max"].get<double>() * 1.5 + 1.0}});
      ADD_FAILURE() << f["name"] << " beyond max accepted";
    } catch (const json::ConfigError& e) {
      EXPECT_EQ(e.field(), f["name"].get<std::string>());
    }
  }
}

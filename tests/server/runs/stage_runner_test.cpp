// Stage runs in process, on the test-only `loopback` backend (one file, registered like the
// built-ins): the stages-file parser, GET /api/stages and runs pick it up; the far side's flags,
// the ADC rail and the applied code fault a run within a sample; the e-stop latches (stored),
// serialises with run creation and is released only by a reset that the far side confirms; a
// stage run below the stage's min_dt is refused naming dt; the pre- and post-roll are stored in
// the trace and obey max_slew; a controller that throws (even `throw 42`) fails the run with its
// message, and one that does not return is faulted by the supervisor, the stage taken safe and
// held until the far side confirms it.
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <future>
#include <thread>

#include "api/api.hpp"
#include "api/openapi.hpp"
#include "api/routes.hpp"
#include "control/plugin_adapter.hpp"
#include "control/plugin_api.hpp"
#include "db/temp_db.hpp"
#include "json/experiment_json.hpp"
#include "runs/run_manager.hpp"
#include "runs/stage_session.hpp"
#include "stages/stage_backend.hpp"
#include "stages/stage_registry.hpp"
#include "test_only_backend.hpp"

using namespace pealab;
using Json = nlohmann::json;
using namespace std::chrono_literals;

namespace {

pealab::testing::LoopbackControl& loopback() { return pealab::testing::loopback_control(); }

// --- Misbehaving controllers, registered through the plugin adapter as a plugin's would be ---
std::atomic<bool> g_release{false};  // lets a hung step return, so the test can clean up
std::atomic<int> g_hung{0};

constexpr std::array<ParamSpec, 1> kSchema{{{"after", "-", 20, 0, 1e6, "samples before it misbehaves"}}};
constexpr std::array<SignalSpec, 0> kNoSignals{};

enum class Misbehave { kNone, kThrowCreate, kThrowStep, kHangStep, kHangCreate };

template <Misbehave M>
class Bad final : public PluginController {
 public:
  explicit Bad(std::span<const double> v) : after_(static_cast<int>(v[0])) {
    if constexpr (M == Misbehave::kThrowCreate) throw 42;
    if constexpr (M == Misbehave::kHangCreate) hang();
  }
  void reset(double, double u_hold) override { u_ = u_hold; }
  double step(const Measurement&, const Setpoint&) override {
    if (++n_ > after_) {
      if constexpr (M == Misbehave::kThrowStep) throw 42;
      if constexpr (M == Misbehave::kHangStep) hang();
    }
    return u_;
  }
  std::span<const double> internals() const override { return {}; }
  void set_params(std::span<const double>) override {}

 private:
  static void hang() {
    g_hung.fetch_add(1);
    while (!g_release.load()) std::this_thread::sleep_for(1ms);
  }
  int after_, n_ = 0;
  double u_ = 0.0;
};

template <Misbehave M>
std::unique_ptr<PluginController> make_bad(std::span<const double> v) {
  return std::make_unique<Bad<M>>(v);
}

void register_bad_controllers() {
  static const bool once = [] {
    const auto add = [](const char* type, std::unique_ptr<PluginController> (*create)(std::span<const double>)) {
      PluginDescriptor d;
      static_cast<ControllerText&>(d) = {type, type, "misbehaves on purpose (tests only)", kSchema, kNoSignals,
                                         {}, {}, nullptr, 100};
      d.create = create;
      register_controller(PluginAdapter::wrap(d, "stage_runner_test", "0"));
    };
    add("bad_hold", &make_bad<Misbehave::kNone>);
    add("bad_throw_create", &make_bad<Misbehave::kThrowCreate>);
    add("bad_throw_step", &make_bad<Misbehave::kThrowStep>);
    add("bad_hang_step", &make_bad<Misbehave::kHangStep>);
    add("bad_hang_create", &make_bad<Misbehave::kHangCreate>);
    return true;
  }();
  (void)once;
}

const Json kStages = Json::parse(R"({"stages": [
  {"name": "loop-1", "backend": "loopback", "gain": 1.0,
   "safety": {"u_min": 0, "u_max": 10, "max_slew": 2000, "x_min": -1, "x_max": 16, "safe_u": 0, "ramp_time": 0.01,
              "max_lost": 5}},
  {"name": "loop-2", "backend": "loopback", "gain": 2.0, "shape": "lag",
   "safety": {"u_min": 0, "u_max": 10, "max_slew": 2000, "x_min": -1, "x_max": 16, "safe_u": 0, "ramp_time": 0.01}}]})");

ExperimentConfig stage_run(const std::string& controller = "open_loop", double duration = 0.2, const char* stage = "loop-1") {
  ExperimentConfig c = json::parse_experiment({{"name", "stage"},
                                               {"duration", duration},
                                               {"settle", 0.02},
                                               {"dt", 0.001},
                                               {"reference", {{"type", "sine"}, {"amplitude", 2.0}, {"offset", 5.0}}},
                                               {"controller", {{"type", controller}}}});
  c.backend.type = "stage";
  c.backend.stage = stage;
  c.realtime.max_consecutive_overruns = 0;  // count only: a loaded test machine is not the subject here
  return c;
}

class StageRuns : public ::testing::Test {
 protected:
  void SetUp() override {
    register_bad_controllers();
    loopback().reset();
    g_release = false;
    g_hung = 0;
    open();
  }
  void TearDown() override {
    g_release = true;  // a hung controller returns, so its threads end before the objects do
    close();
  }
  void open() {
    store_ = std::make_unique<db::RunStore>(tmp_.path());
    registry_ = std::make_unique<stages::StageRegistry>(stages::parse_stages(kStages));
    runs::RunManager::Options mo;
    mo.workers = 1;
    manager_ = std::make_unique<runs::RunManager>(*store_, mo);
    runs::RealtimeSetup rt;
    rt.lock_memory = false;
    manager_->attach_stages(registry_.get(), rt);
    manager_->start("test");
  }
  void close() {
    manager_.reset();
    registry_.reset();
    store_.reset();
  }
  std::string wait_terminal(std::int64_t id, std::chrono::milliseconds timeout = 10s) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      auto r = store_->get_run(id);
      if (r && db::is_terminal_status(r->status)) return r->status;
      std::this_thread::sleep_for(2ms);
    }
    return "timeout";
  }
  void wait_free(const std::string& stage, std::chrono::milliseconds timeout = 5s) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (registry_->holder(stage) != 0 && std::chrono::steady_clock::now() < end) std::this_thread::sleep_for(2ms);
    ASSERT_EQ(registry_->holder(stage), 0) << stage << " still held";
  }
  void wait_running(std::int64_t id) {
    for (int i = 0; i < 5000; ++i) {
      auto live = manager_->find(id);
      if (live && live->state() == runs::LiveState::kRunning && live->published() > 0) return;
      std::this_thread::sleep_for(1ms);
    }
    FAIL() << "run " << id << " did not start";
  }
  std::vector<double> channel(std::int64_t id, const std::string& name) {
    auto c = store_->load_channels(id, {name});
    return c.empty() ? std::vector<double>{} : c[0].samples;
  }

  test::TempDb tmp_;
  std::unique_ptr<db::RunStore> store_;
  std::unique_ptr<stages::StageRegistry> registry_;
  std::unique_ptr<runs::RunManager> manager_;
};

// The test-only backend in every layer: the parser (its field table), GET /api/stages (its
// settings and the backends list), the API document (the Stage schema) and a run on it.
TEST_F(StageRuns, ATestOnlyBackendInOneFileReachesEveryLayer) {
  EXPECT_TRUE(stages::stage_backend_errors().empty());
  ASSERT_NE(stages::find_stage_backend("loopback"), nullptr);
  const Json j = registry_->to_json();
  EXPECT_EQ(j["stages"][1]["backend"], "loopback");
  EXPECT_EQ(j["stages"][1]["gain"], 2.0);
  EXPECT_EQ(j["stages"][1]["shape"], "lag");
  EXPECT_EQ(j["stages"][1]["channels"], 1);  // the field table's default
  bool listed = false;
  for (const auto& b : j["backends"]) listed = listed || b["name"] == "loopback";
  EXPECT_TRUE(listed);
  // The document generated from the routes names it and types its settings from its field table.
  {
    const api::Deps deps(*store_, *manager_, api::ApiOptions{});
    const Json doc = api::openapi_document(api::lab_routes(deps), "test");
    const Json& stage = doc["components"]["schemas"]["Stage"]["properties"];
    const Json& names = stage["backend"]["enum"];
    EXPECT_NE(std::find(names.begin(), names.end(), "loopback"), names.end()) << names.dump();
    EXPECT_EQ(stage["gain"]["type"], "number") << stage.dump();
    EXPECT_EQ(stage["channels"]["type"], "integer");
    EXPECT_EQ(stage["shape"]["enum"], Json::array({"static", "lag"}));
    const Json& backend_names = doc["components"]["schemas"]["StageBackend"]["properties"]["name"]["enum"];
    EXPECT_NE(std::find(backend_names.begin(), backend_names.end(), "loopback"), backend_names.end());
  }
  // Its field table checks the file: a bad choice or an unknown field names its path.
  Json bad = kStages;
  bad["stages"][1]["shape"] = "round";
  EXPECT_THROW(
      {
        try {
          stages::parse_stages(bad);
        } catch (const json::ConfigError& e) {
          EXPECT_STREQ(e.what(), "stages[1].shape: expected static or lag, got \"round\"");
          throw;
        }
      },
      json::ConfigError);
  bad = kStages;
  bad["stages"][0]["address"] = "127.0.0.1:1";
  try {
    stages::parse_stages(bad);
    ADD_FAILURE() << "an address on a loopback stage was taken";
  } catch (const json::ConfigError& e) {
    EXPECT_EQ(std::string(e.what()).rfind("stages[0].address: unknown field (allowed: name, backend, description, "
                                          "calibration, safety, gain, channels, shape) for backend \"loopback\"",
                                          0),
              0u)
        << e.what();
  }
  const auto id = manager_->submit(stage_run(), runs::Pace::kRealtime);
  EXPECT_EQ(wait_terminal(id), "completed");
  EXPECT_EQ(loopback().opens.load(), 1);
}

// The pre-roll from safe_u to the hold voltage and the post-roll back are on the wire within
// max_slew dt (+ one code) and in the stored trace, flagged in `roll`.
TEST_F(StageRuns, PreAndPostRollAreSlewLimitedAndStoredFlagged) {
  const auto id = manager_->submit(stage_run(), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "completed");
  const auto row = store_->get_run(id);
  const Json timing = Json::parse(*row->timing_json);
  // Hold: the sine at t = -settle, about 5 V at 1 V/um: from 0 V at 2 V a sample, 3 samples.
  EXPECT_GE(timing["pre_roll"].get<int>(), 2);
  EXPECT_EQ(timing["post_roll"], 10);  // ramp_time 10 ms at 1 ms
  EXPECT_EQ(timing["safe_confirmed"], true);
  const auto roll = channel(id, "roll");
  const auto u = channel(id, "u");
  const auto t = channel(id, "t");
  const auto pre = static_cast<std::size_t>(timing["pre_roll"].get<int>());
  ASSERT_EQ(roll.size(), pre + 220 + 10);
  for (std::size_t i = 0; i < roll.size(); ++i)
    EXPECT_EQ(roll[i], i < pre ? -1.0 : (i < pre + 220 ? 0.0 : 1.0)) << i;
  for (std::size_t i = 1; i < t.size(); ++i) EXPECT_NEAR(t[i] - t[i - 1], 0.001, 1e-9) << i;
  EXPECT_NEAR(t[pre], -0.02, 1e-12);
  EXPECT_EQ(u.back(), 0.0);
  const auto wire = loopback().wire_copy();
  ASSERT_GT(wire.size(), 200u);
  EXPECT_EQ(wire.front(), 0.0);
  for (std::size_t i = 1; i < wire.size(); ++i)
    EXPECT_LE(std::abs(wire[i] - wire[i - 1]), 2.0 + 10.0 / 65535.0 + 1e-12) << "wire message " << i;
  EXPECT_EQ(row->steps_done, 220) << "the run's samples; the roll rows are beside them";
}

TEST_F(StageRuns, AFarSideFaultFlagFaultsTheRunWithinOneSampleNamingTheFlag) {
  loopback().fault_from = 50;
  const auto id = manager_->submit(stage_run(), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "faulted");
  const auto row = store_->get_run(id);
  EXPECT_EQ(*row->error, "far side: watchdog tripped, output safe");
  EXPECT_EQ(row->steps_done, 51) << "samples 0..50: the one whose reply carried the flag is the last";
}

TEST_F(StageRuns, AReadingAtTheAdcRailFaultsTheRun) {
  loopback().rail_from = 30;
  const auto id = manager_->submit(stage_run(), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "faulted");
  EXPECT_EQ(*store_->get_run(id)->error, "measurement at the ADC rail");
}

TEST_F(StageRuns, AnAppliedCodeOffTheCommandForMaxLostSamplesFaultsTheRun) {
  loopback().mismatch_from = 40;
  const auto id = manager_->submit(stage_run(), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "faulted");
  const auto row = store_->get_run(id);
  EXPECT_EQ(row->error->rfind("far side: applied DAC code differs from the command", 0), 0u) << *row->error;
  EXPECT_EQ(row->steps_done, 45) << "max_lost = 5 samples in a row: 40..44";
}

TEST_F(StageRuns, AStageRunBelowTheStagesMinDtIsRefusedNamingDt) {
  ExperimentConfig c = stage_run();
  c.dt = 50e-6;
  try {
    manager_->submit(c, runs::Pace::kRealtime);
    FAIL() << "dt 50 us was taken";
  } catch (const json::ConfigError& e) {
    EXPECT_EQ(e.field(), "dt");
    EXPECT_NE(std::string(e.what()).find("min_dt (0.0001 s"), std::string::npos) << e.what();
  }
  EXPECT_EQ(registry_->holder("loop-1"), 0);
}

// E-stop: latches every stage (stored), faults the running run (listed, confirmed), refuses new
// runs with 409 text until a reset the far side confirms; the latch survives a restart.
TEST_F(StageRuns, TheEstopLatchesRefusesRunsAndSurvivesARestartUntilAConfirmedReset) {
  const auto id = manager_->submit(stage_run("open_loop", 5.0), runs::Pace::kRealtime);
  wait_running(id);
  const Json e = manager_->estop("test");
  ASSERT_EQ(e["stages"].size(), 2u);
  EXPECT_EQ(e["stages"][0]["stage"], "loop-1");
  EXPECT_EQ(e["stages"][0]["run_id"], id);
  EXPECT_EQ(e["stages"][0]["confirmed"], true);
  EXPECT_EQ(e["stages"][0]["latched"], true);
  EXPECT_EQ(e["stages"][1]["action"], "safe_u commanded") << "idle: over its own link";
  ASSERT_EQ(wait_terminal(id), "faulted");
  EXPECT_EQ(*store_->get_run(id)->error, "emergency stop");
  wait_free("loop-1");
  try {
    manager_->submit(stage_run(), runs::Pace::kRealtime);
    FAIL() << "a run started on an e-stopped stage";
  } catch (const runs::StageUnavailable& u) {
    EXPECT_STREQ(u.what(), "stage 'loop-1' is e-stopped; POST /api/estop/reset to release it");
    EXPECT_EQ(u.stage(), "loop-1");
  }
  const Json st = registry_->to_json()["stages"][0]["estop"];
  EXPECT_EQ(st["latched"], true);
  EXPECT_EQ(st["reason"], "emergency stop");
  EXPECT_EQ(st["source"], "test");
  EXPECT_TRUE(st["at"].is_string());

  // A restart: still latched.
  close();
  open();
  EXPECT_TRUE(registry_->latch("loop-1").latched);
  EXPECT_TRUE(registry_->latch("loop-2").latched);
  EXPECT_THROW(manager_->submit(stage_run(), runs::Pace::kRealtime), runs::StageUnavailable);

  // The far side still reports a fault: the reset is refused (409), the latch stays.
  loopback().idle_fault = true;
  auto [refused, ok] = manager_->reset_estop("loop-1");
  EXPECT_FALSE(ok);
  EXPECT_EQ(refused["stages"][0]["released"], false);
  EXPECT_EQ(refused["stages"][0]["reason"],
            "the far side still reports a fault: far side: fault reported (status bit 6)");
  EXPECT_TRUE(refused["error"].is_string());
  EXPECT_TRUE(registry_->latch("loop-1").latched);
  // No answer at all: refused too (it cannot confirm safe_u).
  loopback().idle_fault = false;
  loopback().silent = true;
  EXPECT_FALSE(manager_->reset_estop("loop-1").second);
  loopback().silent = false;
  // Cleared: one stage released, the other still latched.
  auto [released, ok2] = manager_->reset_estop("loop-1");
  EXPECT_TRUE(ok2) << released.dump();
  EXPECT_FALSE(registry_->latch("loop-1").latched);
  EXPECT_TRUE(registry_->latch("loop-2").latched);
  EXPECT_THROW(manager_->reset_estop("loop-9"), json::ConfigError);
  const auto again = manager_->submit(stage_run(), runs::Pace::kRealtime);
  EXPECT_EQ(wait_terminal(again), "completed");
  EXPECT_THROW(manager_->submit(stage_run("open_loop", 0.2, "loop-2"), runs::Pace::kRealtime), runs::StageUnavailable);
  // Released everywhere: and a restart keeps it released.
  EXPECT_TRUE(manager_->reset_estop("").second);
  close();
  open();
  EXPECT_FALSE(registry_->latch("loop-2").latched);
}

// Run creation and e-stop fired together: every run whose id came back before the e-stop's
// answer is faulted by it and listed in the answer; no run starts after it.
TEST_F(StageRuns, RunCreationAndEstopAreSerialisedPerStage) {
  for (int round = 0; round < 20; ++round) {
    SCOPED_TRACE(round);
    ASSERT_TRUE(manager_->reset_estop("").second);
    std::promise<void> go;
    auto fire = go.get_future().share();
    std::atomic<std::int64_t> created{0};
    std::atomic<bool> refused{false};
    auto submit = std::async(std::launch::async, [&] {
      fire.wait();
      try {
        created = manager_->submit(stage_run("open_loop", 5.0), runs::Pace::kRealtime);
      } catch (const runs::StageUnavailable&) {
        refused = true;
      }
    });
    auto estop = std::async(std::launch::async, [&] {
      fire.wait();
      return manager_->estop("race");
    });
    go.set_value();
    submit.get();
    const Json answer = estop.get();
    ASSERT_TRUE(created.load() > 0 || refused.load());
    if (created.load() > 0) {
      EXPECT_EQ(answer["stages"][0]["run_id"], created.load()) << "a run that got its id before the answer is listed";
      EXPECT_EQ(wait_terminal(created.load()), "faulted");
      EXPECT_EQ(*store_->get_run(created.load())->error, "emergency stop");
    } else {
      EXPECT_TRUE(answer["stages"][0]["run_id"].is_null());
    }
    wait_free("loop-1");
  }
}

TEST_F(StageRuns, AControllerThatThrows42InCreateOrStepFailsTheRunWithItsMessage) {
  auto id = manager_->submit(stage_run("bad_throw_create"), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "failed");
  EXPECT_NE(store_->get_run(id)->error->find("threw in create: an exception that is not a std::exception"),
            std::string::npos)
      << *store_->get_run(id)->error;
  wait_free("loop-1");
  id = manager_->submit(stage_run("bad_throw_step"), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id), "failed");
  EXPECT_NE(store_->get_run(id)->error->find("threw in step: an exception that is not a std::exception"),
            std::string::npos)
      << *store_->get_run(id)->error;
  EXPECT_EQ(channel(id, "u").back(), 0.0) << "ramped to safe_u";
  // Simulated runs alike.
  ExperimentConfig sim = stage_run("bad_throw_create");
  sim.backend.type = "sim";
  id = manager_->submit(sim, runs::Pace::kFast);
  EXPECT_EQ(wait_terminal(id), "failed");
  sim.controller.type = "bad_throw_step";
  id = manager_->submit(sim, runs::Pace::kFast);
  EXPECT_EQ(wait_terminal(id), "failed");
  EXPECT_NE(store_->get_run(id)->error->find("threw in step"), std::string::npos);
}

// A step that never returns: the supervisor faults the run within max(10 periods, 5 ms) (plus
// its poll), ramps the stage to safe_u from its own thread and holds it until the far side
// confirms; stop and e-stop answers say the loop did not confirm.
TEST_F(StageRuns, AControllerThatDoesNotReturnIsFaultedAndTheStageTakenSafeAndHeld) {
  loopback().silent = true;  // the far side will not confirm for now
  const auto id = manager_->submit(stage_run("bad_hang_step", 5.0), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id, 5s), "faulted");
  const auto row = store_->get_run(id);
  EXPECT_EQ(*row->error, "controller did not return within 10 ms (10 periods)");
  EXPECT_EQ(row->steps_done, 20) << "samples 0..19 were published before the 21st step hung";
  EXPECT_EQ(g_hung.load(), 1);
  const Json timing = Json::parse(*row->timing_json);
  EXPECT_EQ(timing["supervisor"]["took_over"], true);
  // Held: no new run until the far side confirms safe_u.
  std::this_thread::sleep_for(50ms);
  EXPECT_NE(registry_->held("loop-1"), "");
  EXPECT_THROW(manager_->submit(stage_run(), runs::Pace::kRealtime), runs::StageUnavailable);
  const auto stop = manager_->stop_and_wait(id, 200ms);
  EXPECT_EQ(stop.outcome, runs::StopOutcome::kAlreadyEnded) << "stored faulted already";
  const Json e = manager_->estop("test");
  EXPECT_EQ(e["stages"][0]["confirmed"], false);
  EXPECT_EQ(e["stages"][0]["action"].get<std::string>().rfind("held: run ", 0), 0u) << e.dump();
  // The supervisor ramped down on the wire from its own thread, ending at safe_u.
  auto wire = loopback().wire_copy();
  EXPECT_EQ(wire.back(), 0.0);
  // The far side answers: confirmed, released (still e-stopped, from the e-stop above).
  loopback().silent = false;
  wait_free("loop-1");
  EXPECT_EQ(registry_->held("loop-1"), "");
  // A step that comes back late changes nothing on the wire.
  const auto before = loopback().wire_copy().size();
  g_release = true;
  std::this_thread::sleep_for(100ms);
  EXPECT_EQ(loopback().wire_copy().size(), before);
}

TEST_F(StageRuns, AStopThatTheLoopDoesNotAcknowledgeSaysSo) {
  // A simulated run whose step hangs: the stop is not confirmed.
  ExperimentConfig sim = stage_run("bad_hang_step", 5.0);
  sim.backend.type = "sim";
  const auto id = manager_->submit(sim, runs::Pace::kRealtime);
  for (int i = 0; i < 2000 && g_hung.load() == 0; ++i) std::this_thread::sleep_for(1ms);
  ASSERT_EQ(g_hung.load(), 1);
  const auto a = manager_->stop_and_wait(id, 200ms);
  EXPECT_EQ(a.outcome, runs::StopOutcome::kStopping);
  EXPECT_FALSE(a.confirmed);
  g_release = true;
  EXPECT_EQ(wait_terminal(id), "stopped");
  // A stage run that behaves: its stop is confirmed.
  const auto st = manager_->submit(stage_run("open_loop", 5.0), runs::Pace::kRealtime);
  wait_running(st);
  const auto b = manager_->stop_and_wait(st, 1s);
  EXPECT_EQ(b.outcome, runs::StopOutcome::kStopping);
  EXPECT_TRUE(b.confirmed);
  EXPECT_EQ(wait_terminal(st), "stopped");
}

TEST_F(StageRuns, ACreateThatDoesNotReturnIsFaultedAtTheSetUpLimit) {
  const auto id = manager_->submit(stage_run("bad_hang_create"), runs::Pace::kRealtime);
  ASSERT_EQ(wait_terminal(id, 6s), "faulted");
  EXPECT_EQ(*store_->get_run(id)->error, "controller did not return within 2000 ms (create or reset)");
  wait_free("loop-1");
}

}  // namespace

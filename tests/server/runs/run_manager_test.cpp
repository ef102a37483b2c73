// RunManager: the run life cycle with every change stored, pacing, stops, live tuning between
// chunks, and the SIGTERM drain.
#include "runs/run_manager.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <future>
#include <thread>

#include "control/controller.hpp"
#include "db/temp_db.hpp"

using namespace pealab;
using namespace std::chrono_literals;

namespace {

ExperimentConfig sine(double duration) {
  ExperimentConfig c;
  c.name = "manager test";
  c.duration = duration;
  c.settle = 0.05;
  return c;
}

std::string wait_terminal(db::RunStore& store, std::int64_t id, std::chrono::milliseconds timeout = 10s) {
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    auto r = store.get_run(id);
    if (r && db::is_terminal_status(r->status)) return r->status;
    std::this_thread::sleep_for(2ms);
  }
  return "timeout";
}

void wait_running(runs::RunManager& m, std::int64_t id) {
  for (int i = 0; i < 2000; ++i) {
    auto live = m.find(id);
    if (live && live->state() == runs::LiveState::kRunning && live->published() > 0) return;
    std::this_thread::sleep_for(1ms);
  }
  FAIL() << "run " << id << " did not start";
}

runs::RunManager::Options opts(int workers, std::size_t queue = 16) {
  runs::RunManager::Options o;
  o.workers = workers;
  o.max_queue = queue;
  return o;
}

}  // namespace

TEST(RunManager, FastRunsCompleteAndAreStoredWithTraces) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(2));
  m.start("restart");
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(m.submit(sine(0.2), runs::Pace::kFast));
  for (auto id : ids) EXPECT_EQ(wait_terminal(store, id), "completed");
  const auto row = store.get_run(ids[0]);
  EXPECT_EQ(row->steps_done, 1250);
  const auto ch = store.channels(ids[0]);
  ASSERT_EQ(ch.size(), 7u);
  EXPECT_EQ(ch[0].samples, 1250);
  // The stored trace is the experiment's, bit for bit.
  Experiment ref(sine(0.2));
  ref.run();
  EXPECT_EQ(store.load_channels(ids[0], {"x"})[0].samples,
            std::vector<double>(ref.trace().channel(2).begin(), ref.trace().channel(2).end()));
  const auto ev = store.events(ids[0]);
  ASSERT_EQ(ev.size(), 3u);  // queued, running, completed
  EXPECT_EQ(ev[1].payload_json, R"({"status":"running"})");
}

// The notes of a submission (its warnings and the gain preset its params came from) are in the
// row from the moment it exists: stored by the transaction that creates it, not after.
TEST(RunManager, ANewRowCarriesItsPresetAndWarnings) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  store.save_preset("lab 1", "pid_dob", R"({"kp":3})");
  runs::RunManager m(store, opts(1));
  runs::SubmitNotes notes;
  notes.warnings.push_back(R"({"field":"dt","message":"a test warning"})");
  notes.preset = "lab 1";
  auto cfg = sine(0.2);
  cfg.controller.type = "pid_dob";
  cfg.controller.params = default_params(*find_controller("pid_dob"));
  // Not started: the row is read before any worker could touch it.
  const auto id = m.submit(cfg, runs::Pace::kFast, std::move(notes));
  const auto row = store.get_run(id);
  ASSERT_TRUE(row);
  EXPECT_EQ(row->preset, "lab 1");
  bool warned = false;
  for (const auto& e : store.events(id)) warned = warned || e.payload_json.find("a test warning") != std::string::npos;
  EXPECT_TRUE(warned);
  EXPECT_FALSE(store.get_run(m.submit(sine(0.2), runs::Pace::kFast))->preset);
}

TEST(RunManager, DivergedRunsSayWhy) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(1));
  m.start("restart");
  auto cfg = sine(0.2);
  cfg.limits.max_abs_u_cmd = 1e-3;
  const auto id = m.submit(cfg, runs::Pace::kFast);
  EXPECT_EQ(wait_terminal(store, id), "diverged");
  EXPECT_EQ(*store.get_run(id)->error, "controller output beyond limits.max_abs_u_cmd");
}

TEST(RunManager, RealtimeIsPacedToTheWallClock) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(1));
  m.start("restart");
  const auto t0 = std::chrono::steady_clock::now();
  const auto id = m.submit(sine(0.25), runs::Pace::kRealtime);  // 0.3 s with the settle
  EXPECT_EQ(wait_terminal(store, id), "completed");
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_GE(wall, 0.3 - 0.034 - 0.005);  // each chunk runs at its start time: the last one at 0.3 s - one chunk
  EXPECT_LT(wall, 3.0);
  const auto ev = store.events(id);
  EXPECT_NE(ev.back().payload_json.find("\"timing\""), std::string::npos) << ev.back().payload_json;
}

TEST(RunManager, StopAndLiveTuningBetweenChunks) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(1));
  m.start("restart");
  const auto id = m.submit(sine(5.0), runs::Pace::kRealtime);
  const auto queued = m.submit(sine(0.1), runs::Pace::kFast);
  wait_running(m, id);

  std::promise<runs::ParamResult> early;
  m.set_params(queued, {{"k", 1.0}}, [&](runs::ParamResult r) { early.set_value(r); });
  EXPECT_EQ(early.get_future().get().outcome, runs::ParamResult::Outcome::kNotRunning) << "a queued run cannot be tuned";

  std::promise<runs::ParamResult> p;
  m.set_params(id, {{"a", 32000.0}}, [&](runs::ParamResult r) { p.set_value(r); });
  auto f = p.get_future();
  ASSERT_EQ(f.wait_for(2s), std::future_status::ready);
  const auto r = f.get();
  ASSERT_EQ(r.outcome, runs::ParamResult::Outcome::kApplied) << r.message;
  EXPECT_EQ(r.applied["a"], 32000.0);
  EXPECT_EQ(m.find(id)->params()["a"], 32000.0);

  EXPECT_EQ(m.stop(id), runs::RunManager::StopOutcome::kStopping);
  EXPECT_EQ(wait_terminal(store, id), "stopped");
  const auto row = store.get_run(id);
  EXPECT_GT(row->steps_done, 0);
  EXPECT_LT(row->steps_done, row->total_steps);
  EXPECT_EQ(store.channels(id)[0].samples, row->steps_done) << "the samples so far are stored";
  int params = 0, stops = 0;
  for (const auto& e : store.events(id)) {
    params += e.kind == "param";
    stops += e.kind == "stop";
    if (e.kind == "stop") {
      EXPECT_TRUE(e.t.has_value());
    }
  }
  EXPECT_EQ(params, 1);
  EXPECT_EQ(stops, 1);
  EXPECT_EQ(wait_terminal(store, queued), "completed") << "the queue moves on";
  EXPECT_EQ(m.stop(id), runs::RunManager::StopOutcome::kAlreadyEnded);
  EXPECT_EQ(m.stop(987654), runs::RunManager::StopOutcome::kNotFound);
}

TEST(RunManager, QueueIsBounded) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(1, 2));
  m.start("restart");
  const auto busy = m.submit(sine(5.0), runs::Pace::kRealtime);
  wait_running(m, busy);
  m.submit(sine(0.1), runs::Pace::kFast);
  m.submit(sine(0.1), runs::Pace::kFast);
  EXPECT_THROW(m.submit(sine(0.1), runs::Pace::kFast), runs::QueueFull);
  EXPECT_EQ(m.counts().queued, 2u);
  EXPECT_EQ(m.counts().running, 1u);
  std::vector<runs::BatchJob> jobs(2, runs::BatchJob{sine(0.1), {}, {}});
  EXPECT_THROW(m.submit_suite("paper", "paper", jobs), runs::QueueFull) << "a suite is queued whole or not at all";
}

TEST(RunManager, ShutdownStopsRunningAndInterruptsQueued) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  std::int64_t running, queued;
  {
    runs::RunManager m(store, opts(1));
    m.start("restart");
    running = m.submit(sine(10.0), runs::Pace::kRealtime);
    queued = m.submit(sine(0.1), runs::Pace::kFast);
    wait_running(m, running);
    const auto t0 = std::chrono::steady_clock::now();
    m.shutdown("the server was shut down (SIGTERM)");
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 2s) << "a drain takes one chunk, not the rest of the run";
    EXPECT_THROW(m.submit(sine(0.1), runs::Pace::kFast), runs::QueueFull);
  }
  EXPECT_EQ(store.get_run(running)->status, "stopped");
  EXPECT_FALSE(store.channels(running).empty());
  EXPECT_EQ(store.get_run(queued)->status, "interrupted");
  EXPECT_EQ(*store.get_run(queued)->error, "the server was shut down (SIGTERM) before the run started");
}

TEST(RunManager, SuiteRunsCarryTheirFinals) {
  test::TempDb tmp;
  db::RunStore store(tmp.path());
  runs::RunManager m(store, opts(2));
  m.start("restart");
  std::vector<runs::BatchJob> jobs;
  for (int i = 0; i < 3; ++i)
    jobs.push_back({sine(0.1), {{"n", i}}, [](const Experiment& e) {
                      return nlohmann::json{{"steps", static_cast<double>(e.steps_done())}};
                    }});
  const auto [suite, ids] = m.submit_suite("paper", "paper", jobs);
  ASSERT_EQ(ids.size(), 3u);
  for (auto id : ids) EXPECT_EQ(wait_terminal(store, id), "completed");
  const auto row = store.get_run(ids[2]);
  ASSERT_TRUE(row->finals_json.has_value());
  EXPECT_EQ(*row->finals_json, R"({"steps":750.0})");
  EXPECT_EQ(*store.get_run(ids[2])->suite_id, suite);
  EXPECT_EQ(store.get_suite(suite)->jobs_json, R"([{"n":0},{"n":1},{"n":2}])");
}

// RunStore on temporary files: the run life cycle, traces round-trip bit for bit, windows,
// listing, events, deletion rules and startup recovery.
#include "db/run_store.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <thread>

#include "db/sqlite.hpp"
#include "temp_db.hpp"

using namespace pealab::db;

namespace {

NewRun make_run(const std::string& name, const std::string& controller = "open_loop") {
  NewRun r;
  r.name = name;
  r.scenario = "sine_1hz";
  r.controller = controller;
  r.config_json = R"({"name":")" + name + R"("})";
  r.dt = 2e-4;
  r.total_steps = 100;
  return r;
}

RunResult make_result(const std::vector<double>& t, const std::vector<double>& x, double e_rms) {
  RunResult r;
  r.status = "completed";
  r.metrics_json = R"({"e_rms":)" + std::to_string(e_rms) + "}";
  r.e_rms = e_rms;
  r.e_rl = NAN;  // stored as NULL
  r.steps_done = static_cast<std::int64_t>(t.size());
  r.dt = 2e-4;
  r.channel_names = {"t", "x"};
  r.channels = {t, x};
  return r;
}

template <class F>
RunFilter with_filter(F f) {
  RunFilter r;
  f(r);
  return r;
}

}  // namespace

TEST(RunStore, LifeCycleIsStoredWithEvents) {
  pealab::test::TempDb tmp;
  RunStore::Options o;
  o.readers = 2;
  o.version = "9.9.9";
  RunStore store(tmp.path(), o);
  const auto id = store.create_run(make_run("first"));
  auto r = store.get_run(id);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, "queued");
  EXPECT_EQ(r->version, "9.9.9");
  EXPECT_EQ(r->created_at.size(), 24u) << r->created_at;  // 2026-12-12T07:40:00.123Z
  EXPECT_EQ(r->created_at.back(), 'Z');
  EXPECT_FALSE(r->started_at);

  EXPECT_TRUE(store.start_run(id));
  EXPECT_FALSE(store.start_run(id)) << "only a queued run starts";
  store.append_event(id, 1.25, "param", R"({"name":"k","value":2})");

  const std::vector<double> t{-0.1, 0.0, 0.1, 0.2}, x{1.0, 2.0 / 3.0, -1e-300, 1e300};
  auto result = make_result(t, x, 0.5);
  result.finals_json = R"({"c_hat_ratio":0.98})";
  EXPECT_TRUE(store.save_result(id, result));
  EXPECT_FALSE(store.save_result(id, make_result(t, x, 0.5))) << "a finished run is not overwritten";

  r = store.get_run(id);
  EXPECT_EQ(r->status, "completed");
  EXPECT_TRUE(r->started_at && r->finished_at);
  EXPECT_EQ(r->steps_done, 4);
  EXPECT_EQ(*r->finals_json, R"({"c_hat_ratio":0.98})");
  const auto ev = store.events(id);
  ASSERT_EQ(ev.size(), 4u);  // queued, running, param, final status
  EXPECT_EQ(ev[0].kind, "status");
  EXPECT_EQ(ev[0].payload_json, R"({"status":"queued"})");
  EXPECT_EQ(ev[2].kind, "param");
  EXPECT_DOUBLE_EQ(*ev[2].t, 1.25);
  EXPECT_FALSE(ev[0].t);

  const auto ch = store.channels(id);
  ASSERT_EQ(ch.size(), 2u);
  EXPECT_EQ(ch[1].name, "x");
  EXPECT_EQ(ch[1].samples, 4);
  const auto data = store.load_channels(id, {"x", "nope", "t"});
  ASSERT_EQ(data.size(), 2u);
  EXPECT_EQ(data[0].samples, x) << "bit for bit";
  EXPECT_EQ(data[1].samples, t);
  const auto window = store.load_channels(id, {"x"}, 1, 3);
  EXPECT_EQ(window[0].samples, (std::vector<double>{2.0 / 3.0, -1e-300}));
  EXPECT_TRUE(store.load_channels(id, {"x"}, 10, 20)[0].samples.empty());
}

TEST(RunStore, SurvivesReopen) {
  pealab::test::TempDb tmp;
  std::int64_t id;
  {
    RunStore store(tmp.path());
    id = store.create_run(make_run("kept"));
    store.start_run(id);
    store.save_result(id, make_result({0, 1}, {2, 3}, 0.1));
  }
  RunStore store(tmp.path());
  EXPECT_EQ(store.get_run(id)->status, "completed");
  EXPECT_EQ(store.load_channels(id, {"x"})[0].samples, (std::vector<double>{2, 3}));
}

TEST(RunStore, ListFiltersSortsAndPages) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  std::vector<std::int64_t> ids;
  for (int i = 0; i < 5; ++i) ids.push_back(store.create_run(make_run("Run " + std::to_string(i), i % 2 ? "asmc" : "open_loop")));
  for (int i = 0; i < 4; ++i) {
    store.start_run(ids[i]);
    store.save_result(ids[i], make_result({0}, {0}, 1.0 / (i + 1)));
  }
  auto page = store.list_runs({});
  EXPECT_EQ(page.total, 5);
  ASSERT_EQ(page.runs.size(), 5u);
  EXPECT_EQ(page.runs.front().id, ids.back()) << "newest first by default";

  page = store.list_runs(with_filter([](RunFilter& f) { f.controller = "asmc"; }));
  EXPECT_EQ(page.total, 2);
  page = store.list_runs(with_filter([](RunFilter& f) { f.status = "queued"; }));
  ASSERT_EQ(page.total, 1);
  EXPECT_EQ(page.runs[0].id, ids[4]);
  page = store.list_runs(with_filter([](RunFilter& f) { f.q = "run 3"; }));
  ASSERT_EQ(page.total, 1);
  EXPECT_EQ(page.runs[0].name, "Run 3");
  page = store.list_runs(with_filter([](RunFilter& f) { f.q = "%"; }));
  EXPECT_EQ(page.total, 0) << "q is a plain substring, not a LIKE pattern";

  page = store.list_runs(with_filter([](RunFilter& f) { f.sort = "e_rms"; }));
  ASSERT_EQ(page.runs.size(), 5u);
  EXPECT_EQ(page.runs[0].id, ids[3]);  // e_rms 0.25, the smallest
  EXPECT_EQ(page.runs[4].id, ids[4]) << "runs without metrics last";
  page = store.list_runs(with_filter([](RunFilter& f) { f.sort = "-e_rms"; f.limit = 2; f.offset = 1; }));
  EXPECT_EQ(page.total, 5);
  ASSERT_EQ(page.runs.size(), 2u);
  EXPECT_EQ(page.runs[0].id, ids[1]);
  page = store.list_runs(with_filter([](RunFilter& f) { f.sort = "name"; }));
  EXPECT_EQ(page.runs[0].name, "Run 0");
}

TEST(RunStore, RunsWithNullMetricsSortLastBothWays) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  auto finish = [&](const std::string& name, const std::string& metrics, double v) {
    const auto id = store.create_run(make_run(name));
    store.start_run(id);
    auto r = make_result({0}, {0}, v);
    r.metrics_json = metrics;
    r.e_rms = r.e_rl = r.e_max = v;
    store.save_result(id, r);
    return id;
  };
  const auto small = finish("small", R"({"e_rl":1,"e_rms":1,"e_max":1,"samples":5})", 1.0);
  const auto big = finish("big", R"({"e_rl":2,"e_rms":2,"e_max":2,"samples":5})", 2.0);
  // Stopped in the settle phase: null figures (NaN -> NULL column).
  const auto null_col = finish("settle", R"({"e_rl":null,"e_rms":null,"e_max":null,"samples":0})", NAN);
  // An older row of the same kind: null in the JSON but 0 in the sort column.
  const auto zero_col = finish("old settle", R"({"e_rl":null,"e_rms":null,"e_max":null,"samples":0})", 0.0);
  const auto queued = store.create_run(make_run("queued"));  // no metrics at all
  for (const std::string key : {"e_rms", "e_rl", "e_max"}) {
    for (const bool desc : {false, true}) {
      const auto page = store.list_runs(with_filter([&](RunFilter& f) { f.sort = (desc ? "-" : "") + key; }));
      ASSERT_EQ(page.runs.size(), 5u);
      EXPECT_EQ(page.runs[0].id, desc ? big : small) << key << " desc=" << desc;
      EXPECT_EQ(page.runs[1].id, desc ? small : big) << key << " desc=" << desc;
      for (std::size_t i = 2; i < 5; ++i) {
        const auto id = page.runs[i].id;
        EXPECT_TRUE(id == null_col || id == zero_col || id == queued) << key << " desc=" << desc << " at " << i;
      }
    }
  }
}

TEST(RunStore, RemoveRefusesActiveRunsAndCascades) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  const auto id = store.create_run(make_run("x"));
  EXPECT_EQ(store.remove_run(id), RemoveResult::kActive);
  store.start_run(id);
  EXPECT_EQ(store.remove_run(id), RemoveResult::kActive);
  store.save_result(id, make_result({0}, {1}, 0.1));
  EXPECT_EQ(store.remove_run(id), RemoveResult::kRemoved);
  EXPECT_EQ(store.remove_run(id), RemoveResult::kNotFound);
  EXPECT_TRUE(store.events(id).empty());
  EXPECT_TRUE(store.channels(id).empty());
}

TEST(RunStore, FinishWithoutResult) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  const auto id = store.create_run(make_run("x"));
  EXPECT_TRUE(store.finish_run(id, "stopped", std::nullopt));
  EXPECT_FALSE(store.finish_run(id, "failed", "late"));
  EXPECT_EQ(store.get_run(id)->status, "stopped");
  EXPECT_FALSE(store.start_run(id));
}

TEST(RunStore, StartupMarksQueuedAndRunningInterrupted) {
  pealab::test::TempDb tmp;
  std::int64_t queued, running, done;
  {
    RunStore store(tmp.path());
    queued = store.create_run(make_run("q"));
    running = store.create_run(make_run("r"));
    done = store.create_run(make_run("d"));
    store.start_run(running);
    store.start_run(done);
    store.save_result(done, make_result({0, 1}, {1, 2}, 0.1));
  }  // as if the process died here
  RunStore store(tmp.path());
  EXPECT_EQ(store.mark_interrupted("server restarted"), 2);
  EXPECT_EQ(store.get_run(queued)->status, "interrupted");
  EXPECT_EQ(*store.get_run(running)->error, "server restarted (the run was running)");
  EXPECT_EQ(*store.get_run(queued)->error, "server restarted (the run was queued)");
  EXPECT_EQ(store.get_run(done)->status, "completed");
  EXPECT_EQ(store.load_channels(done, {"x"})[0].samples, (std::vector<double>{1, 2}));
  EXPECT_EQ(store.events(running).back().payload_json,
            R"j({"status":"interrupted","error":"server restarted (the run was running)"})j");
  EXPECT_EQ(store.mark_interrupted("again"), 0);
}

TEST(RunStore, SuitesStoreTheirRuns) {
  pealab::test::TempDb tmp;
  RunStore store(tmp.path());
  const auto created = store.create_suite("paper", "both", "[1,2]", {make_run("a"), make_run("b")});
  const std::int64_t suite = created.first;
  const auto& ids = created.second;
  ASSERT_EQ(ids.size(), 2u);
  EXPECT_EQ(*store.get_run(ids[1])->suite_id, suite);
  EXPECT_EQ(store.list_runs(with_filter([&](RunFilter& f) { f.suite_id = suite; })).total, 2);
  auto s = store.get_suite(suite);
  ASSERT_TRUE(s);
  EXPECT_EQ(s->jobs_json, "[1,2]");
  EXPECT_FALSE(s->result_json);
  store.set_suite_result(suite, "{}");
  EXPECT_EQ(*store.get_suite(suite)->result_json, "{}");
  EXPECT_FALSE(store.get_suite(suite + 1));
}

TEST(RunStore, ReadersSeeCommittedDataWhileAWriterWorks) {
  pealab::test::TempDb tmp;
  RunStore::Options o;
  o.readers = 2;
  RunStore store(tmp.path(), o);
  const auto id = store.create_run(make_run("big"));
  store.start_run(id);
  std::vector<double> big(2'000'000, 1.5);
  std::thread writer([&] { store.save_result(id, make_result(big, big, 0.1)); });
  for (int i = 0; i < 50; ++i) {
    const auto r = store.get_run(id);
    ASSERT_TRUE(r);
    const auto n = store.channels(id).size();
    // Either before the commit (no traces, running) or after it (both): never half a result.
    if (r->status == "running") EXPECT_TRUE(n == 0 || n == 2);
    else EXPECT_EQ(n, 2u);
  }
  writer.join();
  EXPECT_EQ(store.load_channels(id, {"x"}, 1'999'999)[0].samples, (std::vector<double>{1.5}));
}

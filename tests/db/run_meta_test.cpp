// What RunStore keeps about a run beyond its result: the gain preset and tuning job its params
// came from, the user's tags and note (and filters on them, on metrics and on config values),
// and the reason of every stopped run.
#include <gtest/gtest.h>

#include <stdexcept>

#include "db/run_store.hpp"
#include "db/tune_store.hpp"
#include "temp_db.hpp"

using namespace pealab::db;

namespace {
NewRun row(const std::string& name, const std::string& config = "{}") {
  NewRun r;
  r.name = name;
  r.controller = "pid_dob";
  r.config_json = config;
  r.total_steps = 10;
  return r;
}

// A run ended with metrics {"e_rms": e_rms, "diagnostics": {"chattering": chat}}.
std::int64_t ended(RunStore& s, const std::string& name, double e_rms, const std::string& config = "{}",
                   bool chat = false) {
  const auto id = s.create_run(row(name, config));
  RunResult r;
  r.status = "completed";
  r.metrics_json = "{\"e_rms\":" + std::to_string(e_rms) + ",\"diagnostics\":{\"chattering\":" + (chat ? "true" : "false") + "}}";
  r.e_rms = e_rms;
  EXPECT_TRUE(s.save_result(id, r));
  return id;
}

std::vector<std::string> names(const RunPage& p) {
  std::vector<std::string> out;
  for (const auto& r : p.runs) out.push_back(r.name);
  return out;
}

RunCondition cond(RunCondition::Source src, std::string path, std::string op, double x) {
  return {src, std::move(path), std::move(op), x, ""};
}
}  // namespace

TEST(RunMeta, PresetAndTheTuneJobThatWroteItAreStoredWithTheRun) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  TuneStore tunes(tmp.path());
  const auto job = tunes.create_job({"pid_dob", 40, 1, "[\"sine_1hz\"]", "perturbed", "lab 1"});
  s.save_preset("lab 1", "pid_dob", R"({"kp":1})", job);
  s.save_preset("by hand", "pid_dob", R"({"kp":2})");
  EXPECT_EQ(s.get_preset("lab 1")->tune_job, job);

  NewRun a = row("from the job's preset");
  a.preset = "lab 1";
  NewRun b = row("from a user's preset");
  b.preset = "by hand";
  NewRun c = row("built-in set");
  c.preset = "tuned";
  const auto ia = s.create_run(a), ib = s.create_run(b), ic = s.create_run(c), id = s.create_run(row("no preset"));
  EXPECT_EQ(s.get_run(ia)->preset, "lab 1");
  EXPECT_EQ(s.get_run(ia)->tune_job, job);
  EXPECT_EQ(s.get_run(ib)->preset, "by hand");
  EXPECT_FALSE(s.get_run(ib)->tune_job);
  EXPECT_EQ(s.get_run(ic)->preset, "tuned");
  EXPECT_FALSE(s.get_run(ic)->tune_job);
  EXPECT_FALSE(s.get_run(id)->preset);

  // Saved again by a user, the preset is no longer the job's: later runs do not name the job,
  // earlier ones still do.
  s.save_preset("lab 1", "pid_dob", R"({"kp":3})");
  EXPECT_FALSE(s.get_preset("lab 1")->tune_job);
  NewRun e = row("after the user's edit");
  e.preset = "lab 1";
  EXPECT_FALSE(s.get_run(s.create_run(e))->tune_job);
  EXPECT_EQ(s.get_run(ia)->tune_job, job);
  // The list carries the same provenance.
  RunFilter f;
  f.q = "from the job";
  const auto page = s.list_runs(f);
  ASSERT_EQ(page.runs.size(), 1u);
  EXPECT_EQ(page.runs[0].preset, "lab 1");
  EXPECT_EQ(page.runs[0].tune_job, job);
}

TEST(RunMeta, ASuiteRunsGainSetIsItsJobsGains) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  const auto [suite, ids] =
      s.create_suite("paper", "both", R"([{"gains":"paper"},{"gains":"tuned"},{}])", {row("a"), row("b"), row("c")});
  EXPECT_EQ(s.get_run(ids[0])->preset, "paper");
  EXPECT_EQ(s.get_run(ids[1])->preset, "tuned");
  EXPECT_FALSE(s.get_run(ids[2])->preset) << "a job without gains has none";
}

TEST(RunMeta, TagsAndNoteAreSetReplacedAndDeletedWithTheRun) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  const auto id = s.create_run(row("r"));  // queued: tags and notes are allowed at any status
  auto r = s.update_run_meta(id, std::vector<std::string>{"baseline", "lab b", "baseline"}, std::string("first try"));
  ASSERT_TRUE(r);
  EXPECT_EQ(r->tags, (std::vector<std::string>{"baseline", "lab b"}));  // a set, alphabetical
  EXPECT_EQ(r->note, "first try");
  r = s.update_run_meta(id, std::nullopt, std::string("second"));  // note only: tags stay
  EXPECT_EQ(r->tags, (std::vector<std::string>{"baseline", "lab b"}));
  EXPECT_EQ(r->note, "second");
  r = s.update_run_meta(id, std::vector<std::string>{}, std::nullopt);  // tags cleared, note stays
  EXPECT_TRUE(r->tags.empty());
  EXPECT_EQ(r->note, "second");
  EXPECT_FALSE(s.update_run_meta(id + 100, std::vector<std::string>{"x"}, std::nullopt));
  EXPECT_THROW(s.update_run_meta(id, std::vector<std::string>(kMaxTags + 1, "t"), std::nullopt), std::invalid_argument);
  EXPECT_THROW(s.update_run_meta(id, std::vector<std::string>{std::string(kMaxTagLength + 1, 'a')}, std::nullopt),
               std::invalid_argument);
  EXPECT_THROW(s.update_run_meta(id, std::nullopt, std::string(kMaxNoteLength + 1, 'n')), std::invalid_argument);
  EXPECT_EQ(s.get_run(id)->note, "second") << "a refused update changes nothing";

  s.update_run_meta(id, std::vector<std::string>{"gone"}, std::nullopt);
  ASSERT_TRUE(s.finish_run(id, "failed", std::string("x")));
  ASSERT_EQ(s.remove_run(id), RemoveResult::kRemoved);
  RunFilter f;
  f.tags = {"gone"};
  EXPECT_EQ(s.list_runs(f).total, 0) << "the tags went with the run";
}

TEST(RunMeta, ListFiltersByTagsMetricsAndConfigValues) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  const auto a = ended(s, "a", 0.005, R"({"controller":{"params":{"kp":0.5}},"reference":{"type":"sine"}})");
  const auto b = ended(s, "b", 0.02, R"({"controller":{"params":{"kp":2}},"reference":{"type":"sine"}})", true);
  const auto c = ended(s, "c", 0.009, R"({"controller":{"params":{"kp":1}},"reference":{"type":"step"}})");
  s.create_run(row("queued, no metrics"));
  s.update_run_meta(a, std::vector<std::string>{"tuned", "lab b"}, std::nullopt);
  s.update_run_meta(b, std::vector<std::string>{"tuned"}, std::nullopt);
  s.update_run_meta(c, std::vector<std::string>{"lab b"}, std::nullopt);
  using Src = RunCondition::Source;
  RunFilter f;
  f.sort = "name";
  f.tags = {"tuned"};
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"a", "b"}));
  f.tags = {"tuned", "lab b"};  // every tag must be there
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"a"}));
  f.tags.clear();
  f.where = {cond(Src::kMetrics, "$.e_rms", "<", 0.01)};
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"a", "c"})) << "the queued run has no metrics: no match";
  EXPECT_EQ(s.list_runs(f).total, 2);
  f.where.push_back(cond(Src::kConfig, "$.controller.params.kp", ">=", 1));
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"c"}));
  f.where = {cond(Src::kMetrics, "$.e_rms", "!=", 0.02)};
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"a", "c"}));
  f.where = {RunCondition{Src::kConfig, "$.reference.type", "=", std::nullopt, "sine"}};
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"a", "b"}));
  f.where = {cond(Src::kMetrics, "$.diagnostics.chattering", "=", 1)};  // JSON true is 1
  EXPECT_EQ(names(s.list_runs(f)), (std::vector<std::string>{"b"}));
  for (const char* op : {"<=", ">", "="}) {
    f.where = {cond(Src::kMetrics, "$.e_rms", op, 0.009)};
    const auto got = names(s.list_runs(f));
    const std::vector<std::string> want = std::string(op) == "<=" ? std::vector<std::string>{"a", "c"}
                                          : std::string(op) == ">" ? std::vector<std::string>{"b"}
                                                                   : std::vector<std::string>{"c"};
    EXPECT_EQ(got, want) << op;
  }
  f.where = {cond(Src::kMetrics, "$.e_rms", "~", 1)};
  EXPECT_THROW(s.list_runs(f), std::invalid_argument);
  f.where = std::vector<RunCondition>(kMaxConditions + 1, cond(Src::kMetrics, "$.e_rms", "<", 1));
  EXPECT_THROW(s.list_runs(f), std::invalid_argument);
  f.where = std::vector<RunCondition>(kMaxConditions, cond(Src::kMetrics, "$.e_rms", "<", 1));
  EXPECT_EQ(s.list_runs(f).total, 3) << "every slot in use";
}

TEST(RunMeta, AStoppedRunAlwaysHasAReason) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  // Stopped while queued, after a stop event saying why.
  const auto q = s.create_run(row("queued"));
  s.append_event(q, std::nullopt, "stop", R"({"reason":"requested"})");
  ASSERT_TRUE(s.finish_run(q, "stopped", std::nullopt));
  EXPECT_EQ(s.get_run(q)->error, "stopped by request");
  // Stopped while running, with a result and a stop event of another reason.
  const auto r = s.create_run(row("running"));
  ASSERT_TRUE(s.start_run(r));
  s.append_event(r, 0.5, "stop", R"({"reason":"study stopped"})");
  RunResult res;
  res.status = "stopped";
  res.metrics_json = "{}";
  ASSERT_TRUE(s.save_result(r, res));
  EXPECT_EQ(s.get_run(r)->error, "stopped: study stopped");
  // No stop event at all: still a reason, never null.
  const auto n = s.create_run(row("silent"));
  ASSERT_TRUE(s.finish_run(n, "stopped", std::nullopt));
  EXPECT_EQ(s.get_run(n)->error, "stopped: no reason was recorded");
  // A reason given is kept; other statuses are left as they are.
  const auto g = s.create_run(row("given"));
  ASSERT_TRUE(s.finish_run(g, "stopped", std::string("emergency stop")));
  EXPECT_EQ(s.get_run(g)->error, "emergency stop");
  const auto c = ended(s, "completed", 0.01);
  EXPECT_FALSE(s.get_run(c)->error);
}

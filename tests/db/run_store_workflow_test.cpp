// RunStore's workflow tables and queries: a suite deleted whole (refused while a run is active),
// suites listed with counts, named presets saved/replaced/removed.
#include <gtest/gtest.h>

#include "db/run_store.hpp"
#include "temp_db.hpp"

using namespace pealab::db;

namespace {
NewRun run_row(const std::string& name) {
  NewRun r;
  r.name = name;
  r.controller = "open_loop";
  r.config_json = "{}";
  r.total_steps = 10;
  return r;
}
}  // namespace

TEST(RunStoreWorkflow, SuiteDeletedWholeOnlyWhenNoRunIsActive) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  const auto [suite, ids] = s.create_suite("paper", "paper", "[{},{}]", {run_row("a"), run_row("b")});
  const auto other = s.create_run(run_row("not in the suite"));
  auto listed = s.list_suites();
  ASSERT_EQ(listed.size(), 1u);
  EXPECT_EQ(listed[0].runs, 2);
  EXPECT_EQ(listed[0].active, 2);  // queued
  EXPECT_EQ(s.remove_suite(suite), RemoveResult::kActive);
  ASSERT_TRUE(s.finish_run(ids[0], "stopped", std::nullopt));
  EXPECT_EQ(s.remove_suite(suite), RemoveResult::kActive) << "one run is still queued";
  ASSERT_TRUE(s.finish_run(ids[1], "stopped", std::nullopt));
  EXPECT_EQ(s.list_suites()[0].active, 0);
  EXPECT_EQ(s.remove_suite(suite), RemoveResult::kRemoved);
  EXPECT_FALSE(s.get_suite(suite));
  EXPECT_FALSE(s.get_run(ids[0]));
  EXPECT_FALSE(s.get_run(ids[1]));
  EXPECT_TRUE(s.get_run(other)) << "runs outside the suite stay";
  EXPECT_EQ(s.remove_suite(suite), RemoveResult::kNotFound);
  EXPECT_TRUE(s.list_suites().empty());
}

TEST(RunStoreWorkflow, PresetsSavedReplacedListedRemoved) {
  pealab::test::TempDb tmp;
  RunStore s(tmp.path());
  EXPECT_FALSE(s.get_preset("x"));
  s.save_preset("lab b", "pid_dob", R"({"kp":1})");
  s.save_preset("lab a", "asmc", R"({"k_s":2})");
  s.save_preset("lab b", "pid_dob", R"({"kp":3})");  // same name: replaced
  const auto all = s.list_presets();
  ASSERT_EQ(all.size(), 2u);
  EXPECT_EQ(all[0].name, "lab a");  // by name
  EXPECT_EQ(s.get_preset("lab b")->params_json, R"({"kp":3})");
  EXPECT_TRUE(s.remove_preset("lab b"));
  EXPECT_FALSE(s.remove_preset("lab b"));
  EXPECT_EQ(s.list_presets().size(), 1u);
}

#include "runs/run_writer.hpp"

#include <boost/asio/post.hpp>
#include <future>
#include <limits>

#include "experiment/metrics.hpp"
#include "experiment/run_diagnostics.hpp"
#include "json/diagnostics_json.hpp"
#include "json/experiment_json.hpp"

namespace pealab::runs {

using Json = nlohmann::json;

RunWriter::RunWriter(db::RunStore& store, std::size_t max_live_events)
    : store_(store), max_live_events_(max_live_events) {}

RunWriter::~RunWriter() { join(); }

void RunWriter::join() { pool_.join(); }

void RunWriter::post(std::function<void()> fn) { boost::asio::post(pool_, std::move(fn)); }

void RunWriter::answer(std::function<void(ParamResult)> done, ParamResult result) {
  post([done = std::move(done), result = std::move(result)] { done(result); });
}

void RunWriter::record_event(LiveRun& run, std::optional<double> t, const std::string& kind, Json payload) {
  const std::string text = payload.dump();
  run.add_event({t, kind, std::move(payload)}, max_live_events_);
  post([this, id = run.id(), t, kind, text] {
    try {
      store_.append_event(id, t, kind, text);
    } catch (const std::exception&) {  // a lost event must not take the server down
    }
  });
}

void RunWriter::set_on_stored(std::function<void(std::int64_t)> hook) {
  std::lock_guard lock(mutex_);
  on_stored_ = std::move(hook);
}

void RunWriter::notify_stored(std::int64_t id) {
  std::function<void(std::int64_t)> hook;
  {
    std::lock_guard lock(mutex_);
    hook = on_stored_;
  }
  if (!hook) return;
  try {
    hook(id);
  } catch (...) {  // a failed suite evaluation is retried by no one, and costs no run
  }
}

void RunWriter::finish_without_result(LiveRun& run, const std::string& status, const std::optional<std::string>& error) {
  run.mark_ending(status);  // before the row says so: a stop that reads it must find the run ended
  try {
    store_.finish_run(run.id(), status, error);  // may use the store's reserve on a full disk
  } catch (const std::exception&) {
    // Not stored (database unavailable): the row stays queued/running with no runner; a stop or
    // delete of it still works (RunManager::stop, DELETE with force).
  }
  for (auto& c : run.finish(LiveRun::Final{status, nullptr, error, nullptr}))
    c.done(refused(ParamResult::Outcome::kNotRunning, "the run ended before the change was applied"));
}

void RunWriter::finish_without_result_in_order(LiveRun& run, const std::string& status,
                                               const std::optional<std::string>& error) {
  std::promise<void> done;
  post([&] {
    finish_without_result(run, status, error);
    done.set_value();
  });
  done.get_future().wait();
}

void RunWriter::store_result(LiveRun& run, const Experiment& exp, RunOutcome outcome) {
  // Result: metrics, status, traces; stored in one transaction on the writer thread (after every
  // event this run queued there).
  const auto& tr = exp.trace();
  const Metrics m = exp.metrics();
  db::RunResult result;
  result.status = outcome.status;
  result.error = outcome.error;
  // With its diagnostics: a saturated or chattering run is not a plain "completed".
  const Json metrics = json::result_metrics(exp);
  result.metrics_json = metrics.dump();
  // No sample in the metrics window: the JSON holds nulls, the sort columns NULL (sorted last).
  const double none = std::numeric_limits<double>::quiet_NaN();
  result.e_rl = m.samples ? m.e_rl : none;
  result.e_rms = m.samples ? m.e_rms : none;
  result.e_max = m.samples ? m.e_max : none;
  result.steps_done = exp.steps_done();
  result.dt = exp.config().dt;
  if (!outcome.channel_names.empty()) {
    result.channel_names = std::move(outcome.channel_names);
    result.channels = std::move(outcome.channels);
  } else {
    result.channel_names = tr.channels();
    for (std::size_t i = 0; i < result.channel_names.size(); ++i) result.channels.push_back(tr.channel(i));
  }
  if (run.summarizer()) {
    try {
      result.finals_json = run.summarizer()(exp).dump();
    } catch (const std::exception& e) {
      record_event(run, std::nullopt, "warning", {{"message", std::string("could not summarise the run: ") + e.what()}});
    }
  }
  Json final_event = {{"status", result.status}, {"steps", result.steps_done}};
  if (outcome.error) final_event["error"] = *outcome.error;
  if (!outcome.timing.is_null()) {
    final_event["timing"] = outcome.timing;
    if (run.on_stage()) result.timing_json = outcome.timing.dump();
  }
  result.final_event_json = final_event.dump();
  if (!save(run, result)) return;
  for (auto& c : run.finish(LiveRun::Final{result.status, metrics, outcome.error, outcome.timing}))
    c.done(refused(ParamResult::Outcome::kNotRunning, "the run ended before the change was applied"));
}

bool RunWriter::save(LiveRun& run, const db::RunResult& result) {
  run.mark_ending(result.status);  // before the row says so: a stop that reads it must find the run ended
  std::promise<std::optional<std::string>> saved;
  post([&] {
    try {
      store_.save_result(run.id(), result);
      saved.set_value(std::nullopt);
    } catch (const std::exception& e) {
      saved.set_value(std::string(e.what()));
    }
  });
  if (auto failure = saved.get_future().get()) {
    finish_without_result(run, "failed", "could not store the result: " + *failure);
    return false;
  }
  post([this, id = run.id()] { notify_stored(id); });  // e.g. the suite's last run
  return true;
}

void RunWriter::store_snapshot(LiveRun& run, std::vector<std::string> names, std::vector<std::vector<double>> columns,
                               RunOutcome outcome) {
  const ExperimentConfig& cfg = run.config();
  const auto col = [&](const char* name) -> std::span<const double> {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return columns[i];
    return {};
  };
  const Metrics m = compute_metrics(col("t"), col("xd"), col("x"), col("u"), cfg.metrics.from, cfg.metrics.to);
  Json metrics = json::to_json(m);
  metrics["diagnostics"] = json::to_json(
      diagnose_run(col("t"), col("u"), col("x"), cfg.backend.plant, cfg.metrics.from, cfg.metrics.to));
  db::RunResult result;
  result.status = outcome.status;
  result.error = outcome.error;
  result.metrics_json = metrics.dump();
  const double none = std::numeric_limits<double>::quiet_NaN();
  result.e_rl = m.samples ? m.e_rl : none;
  result.e_rms = m.samples ? m.e_rms : none;
  result.e_max = m.samples ? m.e_max : none;
  result.steps_done = columns.empty() ? 0 : static_cast<std::int64_t>(columns[0].size());
  result.dt = cfg.dt;
  result.channel_names = names;
  for (const auto& c : columns) result.channels.emplace_back(c);
  Json final_event = {{"status", result.status}, {"steps", result.steps_done}};
  if (outcome.error) final_event["error"] = *outcome.error;
  if (!outcome.timing.is_null()) {
    final_event["timing"] = outcome.timing;
    result.timing_json = outcome.timing.dump();
  }
  result.final_event_json = final_event.dump();
  if (!save(run, result)) return;
  for (auto& c : run.finish(LiveRun::Final{result.status, metrics, outcome.error, outcome.timing}))
    c.done(refused(ParamResult::Outcome::kNotRunning, "the run ended before the change was applied"));
}

}  // namespace pealab::runs

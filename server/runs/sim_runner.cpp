#include "runs/sim_runner.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <map>
#include <thread>

#include "control/controller.hpp"
#include "realtime/latency_histogram.hpp"

namespace pealab::runs {

using Json = nlohmann::json;
using Clock = std::chrono::steady_clock;
using Outcome = ParamResult::Outcome;

namespace {

double ms(Clock::duration d) { return std::chrono::duration<double, std::milli>(d).count(); }

// Pacing figures of a realtime run: how late each chunk's deadline was met (the one latency
// histogram of the real-time loop), and what a chunk of the core costs.
struct Timing {
  realtime::LatencyHistogram late;
  double advance_ms_max = 0.0, advance_ms_sum = 0.0;
  std::int64_t chunks = 0, overruns = 0, chunk_steps = 0;
  double period_ms = 0.0;

  Json to_json() const {
    Json j = {{"chunks", chunks}, {"chunk_steps", chunk_steps}, {"period_ms", period_ms},
              {"advance_ms_max", advance_ms_max},
              {"advance_ms_mean", chunks ? advance_ms_sum / static_cast<double>(chunks) : 0.0},
              {"overruns", overruns}};
    if (late.count() > 0) {
      const auto p = late.percentiles();
      j["late_ms_p50"] = p.p50 / 1e3;
      j["late_ms_p99"] = p.p99 / 1e3;
      j["late_ms_max"] = p.max / 1e3;
    }
    return j;
  }
};

}  // namespace

void SimRunner::apply_pending(LiveRun& run, Experiment& exp) {
  std::vector<PendingChange> batch = run.take_pending(true);
  if (batch.empty()) return;
  const auto schema = exp.controller().schema();
  const double t = exp.time();  // the first sample computed with the new values
  // A burst of changes within one chunk is one event per parameter: the value before the chunk
  // and the value it ends with (every change is still answered).
  std::map<std::size_t, std::pair<double, double>> coalesced;  // idx -> (old, value)
  std::vector<std::pair<std::function<void(ParamResult)>, ParamResult>> answers;
  const ControllerInfo* info = find_controller(exp.controller().type());
  for (auto& change : batch) {
    // Checked again on the values as they are now: an earlier change in this batch may have
    // moved a bound the submit-time check relied on.
    std::vector<double> next(exp.controller().params().begin(), exp.controller().params().end());
    for (const auto& [idx, value] : change.values) next[idx] = value;
    if (auto e = info ? check_controller_params(*info, next) : std::nullopt) {
      answers.emplace_back(std::move(change.done), refused(Outcome::kInvalid, e->field + ": " + e->message, e->field));
      continue;
    }
    Json applied = Json::object();
    for (const auto& [idx, value] : change.values) {
      const double old = exp.controller().params()[idx];
      if (!exp.controller().set_param(idx, value)) continue;  // validated before; cannot happen
      const std::string name(schema[idx].name);
      applied[name] = value;
      auto [it, fresh] = coalesced.try_emplace(idx, old, value);
      if (!fresh) it->second.second = value;
    }
    ParamResult res;
    res.applied = std::move(applied);
    res.t = t;
    answers.emplace_back(std::move(change.done), std::move(res));
  }
  run.set_params(params_json(exp.controller()));
  for (const auto& [idx, v] : coalesced)
    writer_.record_event(run, t, "param", {{"name", std::string(schema[idx].name)}, {"value", v.second}, {"old", v.first}});
  // Answered from the writer thread, after the events above are stored: a client that reads
  // the run right after the answer sees them.
  for (auto& [done, res] : answers) writer_.answer(std::move(done), std::move(res));
}

void SimRunner::execute(LiveRun& run) {
  // Setup (may allocate a large trace; may throw, a plugin's create or reset included: the
  // controller adapter turns whatever it throws into a std::exception naming it).
  try {
    run.attach(std::make_unique<Experiment>(run.config()));
  } catch (const std::exception& e) {
    writer_.finish_without_result(run, "failed", std::string("could not build the experiment: ") + e.what());
    return;
  } catch (...) {
    writer_.finish_without_result(run, "failed", "could not build the experiment: an exception that is not a std::exception");
    return;
  }
  Experiment& exp = *run.experiment();
  // Live first, then stored: whoever reads "running" from the database finds a live run that
  // takes gain changes (applied from the first chunk on).
  run.set_running(params_json(exp.controller()));
  try {
    if (!writer_.store().start_run(run.id())) {  // stopped or deleted in between
      writer_.finish_without_result(run, "failed", "the run was no longer queued");
      return;
    }
  } catch (const std::exception& e) {
    writer_.finish_without_result(run, "failed", std::string("database: ") + e.what());
    return;
  }

  const bool realtime = run.pace() == Pace::kRealtime;
  const std::int64_t chunk =
      realtime ? std::max<std::int64_t>(1, std::llround(options_.realtime_chunk_s / exp.config().dt))
               : static_cast<std::int64_t>(std::max<std::size_t>(1, options_.fast_chunk));
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(static_cast<double>(chunk) * exp.config().dt));
  auto timing = std::make_unique<Timing>();
  timing->chunk_steps = chunk;
  timing->period_ms = ms(period);
  bool warned = false;

  auto deadline = Clock::now();
  while (true) {
    apply_pending(run, exp);
    if (run.stop_requested() && exp.status() == RunStatus::kRunning) {
      writer_.record_event(run, exp.time(), "stop", {{"reason", run.stop_reason()}});
      exp.stop();
      run.acknowledge();
    }
    if (exp.status() != RunStatus::kRunning) break;
    const auto t0 = Clock::now();
    const RunStatus st = exp.advance(chunk);
    const auto t1 = Clock::now();
    run.publish(exp.steps_done());
    if (realtime) {
      ++timing->chunks;
      timing->advance_ms_max = std::max(timing->advance_ms_max, ms(t1 - t0));
      timing->advance_ms_sum += ms(t1 - t0);
    }
    if (st != RunStatus::kRunning) break;
    if (realtime) {
      deadline += period;
      if (t1 > deadline) {
        ++timing->overruns;
        if (t1 - deadline > period && !warned) {  // more than a chunk behind: say so, resync
          warned = true;
          writer_.record_event(run, exp.time(), "warning",
                               {{"message", "realtime pacing fell behind the wall clock"}, {"behind_ms", ms(t1 - deadline)}});
          deadline = t1;
        }
      }
      std::this_thread::sleep_until(deadline);
      timing->late.add(std::chrono::duration_cast<std::chrono::nanoseconds>(Clock::now() - deadline).count());
    }
  }

  const RunStatus st = exp.status();
  RunOutcome out;
  out.status = to_string(st);
  if (st == RunStatus::kDiverged) out.error = exp.divergence_reason();
  if (const char* fault = exp.controller().fault()) {  // a plugin threw: the run failed, it did not diverge
    out.status = "failed";
    out.error = std::string(fault);
  }
  out.timing = realtime ? timing->to_json() : Json(nullptr);
  writer_.store_result(run, exp, std::move(out));
}

}  // namespace pealab::runs

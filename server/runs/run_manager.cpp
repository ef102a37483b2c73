#include "runs/run_manager.hpp"

#include "storage/trace_storage.hpp"

namespace pealab::runs {

using Json = nlohmann::json;

RunManager::RunManager(db::RunStore& store, Options options)
    : writer_(store, options.max_live_events),
      sim_(writer_, SimRunner::Options{options.fast_chunk, options.realtime_chunk_s}),
      queue_(writer_, sim_, RunQueue::Options{options.workers, options.max_queue}),
      stages_(std::make_unique<StageRunner>(writer_, nullptr, RealtimeSetup{})) {
  // The runs it stores may leave channels to regeneration (their record set): the store gets
  // the re-simulation that gives them back.
  writer_.store().set_regenerator(storage::regenerator());
}

RunManager::~RunManager() {
  shutdown("server stopped");
  writer_.join();
}

void RunManager::attach_stages(stages::StageRegistry* registry, RealtimeSetup setup) {
  stages_ = std::make_unique<StageRunner>(writer_, registry, setup);
}

int RunManager::start(const std::string& reason) {
  const int n = writer_.store().mark_interrupted(reason);
  queue_.start();
  return n;
}

std::int64_t RunManager::submit(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes) {
  if (cfg.backend.type == "stage") return stages_->submit(cfg, std::move(notes));
  return queue_.submit(cfg, pace, std::move(notes));
}

std::pair<std::int64_t, std::vector<std::int64_t>> RunManager::submit_suite(const std::string& kind,
                                                                            const std::string& gains,
                                                                            const std::vector<BatchJob>& jobs) {
  return queue_.submit_suite(kind, gains, jobs);
}

std::shared_ptr<LiveRun> RunManager::find(std::int64_t id) const {
  if (auto r = queue_.find(id)) return r;
  return stages_->find(id);
}

RunManager::Counts RunManager::counts() const { return {queue_.queued(), queue_.running() + stages_->running()}; }

std::vector<std::pair<std::int64_t, std::string>> RunManager::active_runs() const {
  auto out = stages_->active();
  for (const auto id : queue_.active_ids()) out.emplace_back(id, "");
  return out;
}

RunManager::StopOutcome RunManager::stop(std::int64_t id, const std::string& reason) {
  if (const auto o = queue_.stop(id, reason); o != StopOutcome::kNotFound) return o;
  if (const auto o = stages_->stop(id, reason); o != StopOutcome::kNotFound) return o;
  // Not in memory: unknown, ended, or a run whose final state could not be stored (e.g. the
  // disk was full when it started): that one is ended now.
  const auto row = writer_.store().get_run(id);
  if (!row) return StopOutcome::kNotFound;
  if (db::is_terminal_status(row->status)) return StopOutcome::kAlreadyEnded;
  writer_.store().finish_run(id, "stopped",
                             "stopped by request; no worker held the run (its final state had not been stored)");
  return StopOutcome::kStopped;
}

RunManager::StopAnswer RunManager::stop_and_wait(std::int64_t id, std::chrono::milliseconds wait,
                                                 const std::string& reason) {
  auto run = find(id);
  const StopOutcome o = stop(id, reason);
  if (o != StopOutcome::kStopping || !run) return {o, o != StopOutcome::kNotFound};
  return {o, run->wait_acknowledged(wait)};
}

void RunManager::set_params(std::int64_t id, const Json& params, std::function<void(ParamResult)> done) {
  auto run = find(id);
  if (!run) {
    auto row = writer_.store().get_run(id);
    if (!row) return done(refused(ParamResult::Outcome::kNotFound, "no run " + std::to_string(id)));
    return done(refused(ParamResult::Outcome::kNotRunning,
                        "run " + std::to_string(id) + " is " + row->status + ", not running"));
  }
  request_params(*run, params, std::move(done));
}

void RunManager::set_on_stored(std::function<void(std::int64_t)> hook) { writer_.set_on_stored(std::move(hook)); }

Json RunManager::estop(const std::string& source) { return stages_->estop(source); }

std::pair<Json, bool> RunManager::reset_estop(const std::string& stage) { return stages_->reset_estop(stage); }

bool RunManager::post_task(std::function<void()> task) { return queue_.post_task(std::move(task)); }

bool RunManager::stopping() const { return queue_.stopping(); }

int RunManager::shutdown(const std::string& reason) {
  if (shut_down_) return left_behind_;
  shut_down_ = true;
  // Both kinds of runs are asked to stop first, then waited for within one grace period.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(3);
  stages_->begin_shutdown(reason);
  left_behind_ = queue_.shutdown(reason, std::chrono::duration_cast<std::chrono::milliseconds>(
                                             deadline - std::chrono::steady_clock::now()));
  left_behind_ += stages_->finish_shutdown(deadline);
  writer_.join();  // every queued write is done (a thread left behind cannot queue more)
  return left_behind_;
}

}  // namespace pealab::runs

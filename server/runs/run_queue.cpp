#include "runs/run_queue.hpp"

#include <algorithm>

#include "control/controller.hpp"
#include "json/experiment_json.hpp"

namespace pealab::runs {

using Json = nlohmann::json;
using Outcome = ParamResult::Outcome;

db::NewRun run_row(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes) {
  db::NewRun r;
  r.warnings = std::move(notes.warnings);
  if (!notes.preset.empty()) r.preset = std::move(notes.preset);
  r.name = cfg.name;
  r.scenario = cfg.scenario;
  r.pace = to_string(pace);
  r.controller = cfg.controller.type;
  r.backend = cfg.backend.type;
  r.config_json = json::to_json(cfg).dump();
  r.dt = cfg.dt;
  r.total_steps = cfg.total_steps();
  if (cfg.backend.type == "stage") r.stage = cfg.backend.stage;
  if (const ControllerInfo* info = find_controller(cfg.controller.type); info && !info->plugin_file.empty()) {
    r.plugin_file = info->plugin_file;
    r.plugin_sha256 = info->plugin_sha256;
  }
  return r;
}

void request_params(LiveRun& run, const Json& params, std::function<void(ParamResult)> done) {
  const std::string id = std::to_string(run.id());
  if (run.state() != LiveState::kRunning)
    return done(refused(Outcome::kNotRunning, "run " + id + " is " + run.status() + ", not running"));
  if (!params.is_object() || params.empty())
    return done(refused(Outcome::kInvalid, "expected an object of parameter values, e.g. {\"kp\": 1.0}"));
  const ControllerInfo* info = find_controller(run.config().controller.type);
  if (!info) return done(refused(Outcome::kNotRunning, "the run's controller has no schema"));
  const Json current = run.params();
  std::vector<double> base;
  for (const auto& s : info->schema) base.push_back(current.value(std::string(s.name), s.default_value));
  PendingChange change;
  try {
    const auto values = json::parse_params(params, info->schema, base, "");
    // The core's check on the current values with the change applied (u_min < u_max...).
    if (auto e = check_controller_params(*info, values))
      return done(refused(Outcome::kInvalid, e->field + ": " + e->message, e->field));
    for (auto it = params.begin(); it != params.end(); ++it) {
      const auto idx = *find_param(info->schema, it.key());
      change.values.emplace_back(idx, values[idx]);
    }
  } catch (const json::ConfigError& e) {
    return done(refused(Outcome::kInvalid, e.what(), e.field()));
  }
  change.done = done;
  switch (run.enqueue_change(std::move(change))) {
    case LiveRun::Enqueued::kOk: return;
    case LiveRun::Enqueued::kBusy:
      return done(refused(Outcome::kBusy, "too many changes waiting for the run's next chunk; slow down"));
    case LiveRun::Enqueued::kNotRunning:
      return done(refused(Outcome::kNotRunning, "run " + id + " is " + run.status() + ", not running"));
  }
}

RunQueue::RunQueue(RunWriter& writer, SimRunner& runner, Options options)
    : writer_(writer), runner_(runner), options_(options) {}

RunQueue::~RunQueue() { shutdown("server stopped"); }

void RunQueue::start() {
  std::lock_guard lock(mutex_);
  for (int i = 0; i < std::max(1, options_.workers); ++i) {
    workers_.push_back(std::make_unique<Worker>());
    const std::size_t index = workers_.size() - 1;
    workers_.back()->thread = std::thread([this, index] { worker_loop(index); });
  }
}

void RunQueue::enqueue_locked(std::shared_ptr<LiveRun> run) {
  active_[run->id()] = run;
  queue_.push_back(std::move(run));
}

std::int64_t RunQueue::submit(const ExperimentConfig& cfg, Pace pace, SubmitNotes notes) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw QueueFull("the server is shutting down");
    if (queue_.size() + reserved_ >= options_.max_queue)
      throw QueueFull("the run queue is full (" + std::to_string(options_.max_queue) + " runs waiting); try later");
    ++reserved_;
  }
  std::int64_t id = 0;
  try {
    id = writer_.store().create_run(run_row(cfg, pace, std::move(notes)));
  } catch (...) {
    std::lock_guard lock(mutex_);
    --reserved_;
    throw;
  }
  auto run = std::make_shared<LiveRun>(id, cfg, pace);
  {
    std::lock_guard lock(mutex_);
    --reserved_;
    enqueue_locked(std::move(run));
  }
  cv_.notify_one();
  return id;
}

std::pair<std::int64_t, std::vector<std::int64_t>> RunQueue::submit_suite(const std::string& kind,
                                                                          const std::string& gains,
                                                                          const std::vector<BatchJob>& jobs) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw QueueFull("the server is shutting down");
    if (queue_.size() + reserved_ + jobs.size() > options_.max_queue)
      throw QueueFull("the run queue cannot take " + std::to_string(jobs.size()) + " more runs (limit " +
                      std::to_string(options_.max_queue) + "); try later");
    reserved_ += jobs.size();
  }
  std::vector<db::NewRun> rows;
  Json descriptors = Json::array();
  for (const auto& j : jobs) {
    rows.push_back(run_row(j.config, Pace::kFast));
    descriptors.push_back(j.descriptor);
  }
  std::pair<std::int64_t, std::vector<std::int64_t>> ids;
  try {
    ids = writer_.store().create_suite(kind, gains, descriptors.dump(), rows);
  } catch (...) {
    std::lock_guard lock(mutex_);
    reserved_ -= jobs.size();
    throw;
  }
  {
    std::lock_guard lock(mutex_);
    reserved_ -= jobs.size();
    for (std::size_t i = 0; i < jobs.size(); ++i)
      enqueue_locked(std::make_shared<LiveRun>(ids.second[i], jobs[i].config, Pace::kFast, jobs[i].summarize));
  }
  cv_.notify_all();
  return ids;
}

std::shared_ptr<LiveRun> RunQueue::find(std::int64_t id) const {
  std::lock_guard lock(mutex_);
  auto it = active_.find(id);
  return it == active_.end() ? nullptr : it->second;
}

std::size_t RunQueue::queued() const {
  std::lock_guard lock(mutex_);
  return queue_.size();
}

std::size_t RunQueue::running() const {
  std::lock_guard lock(mutex_);
  return running_;
}

std::vector<std::int64_t> RunQueue::active_ids() const {
  std::lock_guard lock(mutex_);
  std::vector<std::int64_t> ids;
  for (const auto& [id, run] : active_) ids.push_back(id);
  return ids;
}

StopOutcome RunQueue::stop(std::int64_t id, const std::string& reason) {
  std::shared_ptr<LiveRun> queued;
  {
    std::lock_guard lock(mutex_);
    auto it = active_.find(id);
    if (it == active_.end()) return StopOutcome::kNotFound;
    auto q = std::find(queue_.begin(), queue_.end(), it->second);
    if (q == queue_.end()) {
      // Its final status is out or being stored (a reader may already see "stopped") while its
      // worker still stores the rest: it has ended, a second stop is not "stopping".
      if (!it->second->ended_as().empty()) return StopOutcome::kAlreadyEnded;
      it->second->request_stop(reason);
      return StopOutcome::kStopping;
    }
    queued = *q;
    queue_.erase(q);
    active_.erase(it);
  }
  writer_.record_event(*queued, std::nullopt, "stop", {{"reason", reason}});
  // The event write is queued on the writer thread; the status change follows it there, in order.
  writer_.finish_without_result_in_order(*queued, "stopped", std::nullopt);
  return StopOutcome::kStopped;
}

void RunQueue::worker_loop(std::size_t index) {
  Worker& self = *workers_[index];
  for (;;) {
    std::shared_ptr<LiveRun> run;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [&] { return stopping_ || !queue_.empty() || !tasks_.empty(); });
      if (stopping_) break;  // shutdown() takes care of what is still queued
      if (queue_.empty()) {  // a study point: no LiveRun, no trace, stored by its owner
        auto task = std::move(tasks_.front());
        tasks_.pop_front();
        ++running_;
        lock.unlock();
        try {
          task();
        } catch (...) {  // the task's owner records its own failures
        }
        lock.lock();
        --running_;
        continue;
      }
      run = std::move(queue_.front());
      queue_.pop_front();
      ++running_;
      self.current = run;
    }
    try {
      runner_.execute(*run);
    } catch (...) {  // never: the runner stores its failures; a worker must not take the server down
      writer_.finish_without_result(*run, "failed", "internal error while running");
    }
    {
      std::lock_guard lock(mutex_);
      --running_;
      active_.erase(run->id());
      self.current.reset();
    }
  }
  std::lock_guard lock(mutex_);
  self.done = true;
  idle_cv_.notify_all();
}

bool RunQueue::post_task(std::function<void()> task) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return false;
    tasks_.push_back(std::move(task));
  }
  cv_.notify_one();
  return true;
}

bool RunQueue::stopping() const {
  std::lock_guard lock(mutex_);
  return stopping_;
}

int RunQueue::shutdown(const std::string& reason, std::chrono::milliseconds grace) {
  std::deque<std::shared_ptr<LiveRun>> queued;
  std::vector<std::shared_ptr<LiveRun>> running;
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && workers_.empty()) return 0;
    stopping_ = true;
    queued.swap(queue_);
    tasks_.clear();
    for (auto& [id, run] : active_)
      if (std::find(queued.begin(), queued.end(), run) == queued.end()) running.push_back(run);
    for (auto& r : queued) active_.erase(r->id());
  }
  cv_.notify_all();
  for (auto& r : running) r->request_stop(reason);
  for (auto& r : queued) writer_.finish_without_result_in_order(*r, "interrupted", reason + " before the run started");
  // Wait for the workers, but not for ever: a plugin whose step never returns holds its worker.
  const auto until = std::chrono::steady_clock::now() + grace;
  std::vector<std::unique_ptr<Worker>> workers;
  std::vector<std::shared_ptr<LiveRun>> hung;
  {
    std::unique_lock lock(mutex_);
    idle_cv_.wait_until(lock, until, [&] {
      return std::all_of(workers_.begin(), workers_.end(), [](const auto& w) { return w->done; });
    });
    for (auto& w : workers_)
      if (!w->done && w->current) hung.push_back(w->current);
    workers.swap(workers_);
  }
  int left = 0;
  for (auto& w : workers) {
    bool done = false;
    {
      std::lock_guard lock(mutex_);
      done = w->done;
    }
    if (done) {
      w->thread.join();
    } else {
      w->thread.detach();  // it may never return; the process exits without it
      w.release();         // its Worker stays valid for it (leaked on purpose)
      ++left;
    }
  }
  // Their runs are told truthfully: the controller did not return, so the run could not stop.
  for (auto& r : hung)
    writer_.finish_without_result_in_order(
        *r, "failed",
        "the controller did not return (its step had not come back when the server shut down: " + reason + ")");
  return left;
}

}  // namespace pealab::runs

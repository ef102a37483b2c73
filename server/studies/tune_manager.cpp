#include "studies/tune_manager.hpp"

#include <algorithm>
#include <cmath>

#include "control/controller.hpp"
#include "experiment/tuning.hpp"
#include "experiment/loop_probe.hpp"
#include "json/loop_json.hpp"
#include "suite/suite_runner.hpp"

namespace pealab::studies {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct TuneManager::Active {
  std::int64_t id = 0;
  TuneRequest request;
  std::atomic<bool> cancel{false};     // the user asked to stop: save the best so far
  std::atomic<bool> interrupt{false};  // the server is stopping: end without a preset
  std::mutex mutex;                    // guards what follows
  std::string status = "queued";
  int evaluations = 0;
  double best_cost = NAN;
  std::vector<double> history;
  Clock::time_point started{};
};

namespace {

json number_or_null(std::optional<double> v) { return v && std::isfinite(*v) ? json(*v) : json(nullptr); }

json job_json(const db::TuneJobRow& r, bool with_history) {
  json j = {{"id", r.id},
            {"controller", r.controller},
            {"budget", r.budget},
            {"seed", r.seed},
            {"scenarios", json::parse(r.scenarios_json, nullptr, false)},
            {"stage", r.stage},
            {"preset", r.preset},
            {"preset_saved", r.preset_saved},
            {"status", r.status},
            {"progress", {{"evaluations", r.evaluations}, {"budget", r.budget}, {"best_cost", number_or_null(r.best_cost)}}},
            {"paper_cost", number_or_null(r.paper_cost)},
            {"params", r.params_json ? json::parse(*r.params_json, nullptr, false) : json(nullptr)},
            {"error", r.error ? json(*r.error) : json(nullptr)},
            {"created_at", r.created_at},
            {"started_at", r.started_at ? json(*r.started_at) : json(nullptr)},
            {"finished_at", r.finished_at ? json(*r.finished_at) : json(nullptr)},
            {"margins", r.margins_json ? json::parse(*r.margins_json, nullptr, false) : json(nullptr)},
            {"url", "/api/tune/" + std::to_string(r.id)}};
  const json o = json::parse(r.options_json, nullptr, false);  // {"max_ms_db", "objective", "fixed"}
  j["max_ms_db"] = o.is_object() ? o.value("max_ms_db", json(nullptr)) : json(nullptr);
  j["objective"] = o.is_object() ? o.value("objective", json::object()) : json::object();
  j["fixed"] = o.is_object() ? o.value("fixed", json::object()) : json::object();
  if (with_history) j["history"] = json::parse(r.history_json, nullptr, false);
  return j;
}

// The best candidate as a complete {"name": value} object in schema order (a preset means the
// same gains later, even if the schema's defaults change: as POST /api/gain-presets stores it).
json params_json(const std::string& type, const std::vector<double>& params) {
  json out = json::object();
  if (const ControllerInfo* info = find_controller(type))
    for (std::size_t i = 0; i < info->schema.size() && i < params.size(); ++i)
      out[std::string(info->schema[i].name)] = params[i];
  return out;
}

}  // namespace

TuneManager::TuneManager(db::RunStore& store, runs::RunManager& runs, const std::string& db_path, Options options)
    : store_(store), runs_(runs), jobs_(std::make_shared<db::TuneStore>(db_path)), options_(options) {
  // As for studies: a read-only or full store still serves what it holds; the recovery write
  // waits for a writable start.
  try {
    if (store_.writable()) jobs_->mark_interrupted();
  } catch (const std::exception&) {
  }
}

TuneManager::~TuneManager() {
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, a] : active_) a->interrupt = true;  // a running search ends after its batch
  }
  life_.end();  // waits for the job running now
  std::lock_guard lock(mutex_);
  for (auto& [id, a] : active_) {
    try {
      jobs_->finish_job(id, "interrupted", db::TuneJobProgress{}, false, std::string("the server stopped"));
    } catch (...) {
    }
  }
}

std::int64_t TuneManager::submit(const TuneRequest& request) {
  std::lock_guard lock(mutex_);
  if (active_.size() >= options_.max_jobs)
    throw TuneJobsFull(std::to_string(active_.size()) + " tuning jobs are queued or running (at most " +
                       std::to_string(options_.max_jobs) + "); stop one (POST /api/tune/{id}/stop) or wait");
  if (runs_.stopping()) throw runs::QueueFull("the server is shutting down");
  store_.require_room();  // DiskFull / Unavailable: no job is created
  db::NewTuneJob n;
  n.controller = request.controller;
  n.budget = request.budget;
  n.seed = static_cast<std::int64_t>(request.seed);
  n.scenarios_json = json(request.scenarios).dump();
  n.stage = request.stage;
  n.preset = request.preset;
  json fixed = json::object();
  for (const auto& [k, v] : request.fixed) fixed[k] = v;
  n.options_json = json{{"max_ms_db", std::isfinite(request.max_ms_db) ? json(request.max_ms_db) : json(nullptr)},
                        {"objective", {{"step_emax_weight", request.step_emax_weight}}},
                        {"fixed", fixed}}
                       .dump();
  auto a = std::make_shared<Active>();
  a->request = request;
  a->id = jobs_->create_job(n);
  active_[a->id] = a;
  pending_.push_back(a->id);
  start_next_locked();
  return a->id;
}

void TuneManager::start_next_locked() {
  while (running_ < options_.max_running && !pending_.empty()) {
    const std::int64_t id = pending_.front();
    pending_.pop_front();
    auto a = active_.at(id);
    // The job holds one worker of the pool for its whole search; tune_controller runs its
    // candidates on that thread (threads = 1), so the pool stays the bound on CPU use.
    const bool queued = runs_.post_task([this, life = life_.handle(), a] {
      const runs::TaskLifeline::Visit alive(life);
      if (!alive) return;
      run_job(a);
    });
    if (!queued) {  // the server is stopping
      try {
        jobs_->finish_job(id, "interrupted", db::TuneJobProgress{}, false, std::string("the server stopped"));
      } catch (...) {
      }
      active_.erase(id);
      continue;
    }
    ++running_;
  }
}

void TuneManager::run_job(const std::shared_ptr<Active>& a) {
  const TuneRequest& q = a->request;
  const auto progress_now = [&a] {
    std::lock_guard lock(a->mutex);
    db::TuneJobProgress p;
    p.evaluations = a->evaluations;
    if (std::isfinite(a->best_cost)) p.best_cost = a->best_cost;
    if (!a->history.empty()) p.paper_cost = a->history.front();  // candidate 0 is the Table 1 point
    p.history_json = json(a->history).dump();
    return p;
  };
  std::string status = "failed";
  std::optional<std::string> error;
  db::TuneJobProgress final_progress;
  bool saved = false;
  try {
    {
      std::lock_guard lock(a->mutex);
      if (a->cancel.load()) throw std::runtime_error("cancelled before it started");
      a->status = "running";
      a->started = Clock::now();
    }
    jobs_->start_job(a->id);
    auto last_save = Clock::now();
    const TuneObserver observe = [&](const TuneProgress& p) {
      {
        std::lock_guard lock(a->mutex);
        a->evaluations = p.evaluations;
        a->best_cost = p.best_cost;
        a->history.assign(p.history.begin(), p.history.end());
      }
      // Written every second, so a restart shows how far an interrupted job got.
      if (Clock::now() - last_save >= std::chrono::seconds(1)) {
        last_save = Clock::now();
        try {
          jobs_->save_progress(a->id, progress_now());
        } catch (...) {
        }
      }
      if (runs_.stopping()) a->interrupt = true;
      return !a->cancel.load() && !a->interrupt.load();
    };
    const TuneResult r = suite::tune_controller(q.controller, q.budget, q.seed, 1, q.target(), observe);
    {
      std::lock_guard lock(a->mutex);
      a->evaluations = r.evaluations;
      a->best_cost = r.cost;
      a->history = r.history;
    }
    final_progress = progress_now();
    final_progress.paper_cost = r.paper_cost;
    const json params = params_json(q.controller, r.params);
    final_progress.params_json = params.dump();
    // The result's loop, measured on its stage (what the Ms limit held it to).
    if (const auto loop = probe_loop(q.controller, r.params, q.stage))
      final_progress.margins_json = pealab::json::to_json(loop->loop.margins).dump();
    status = !r.cancelled ? "completed" : a->interrupt.load() ? "interrupted" : "cancelled";
    if (status == "interrupted") {
      error = "the server stopped; the best so far is kept here but not saved as a preset";
    } else {
      try {
        store_.save_preset(q.preset, q.controller, params.dump(), a->id);  // runs from it name this job
        saved = true;
      } catch (const std::exception& e) {
        error = std::string("the result could not be saved as preset '") + q.preset + "': " + e.what();
      }
    }
  } catch (const std::exception& e) {
    final_progress = progress_now();
    status = a->cancel.load() ? "cancelled" : "failed";
    error = e.what();
  }
  try {
    jobs_->finish_job(a->id, status, final_progress, saved, error);
  } catch (...) {
  }
  std::lock_guard lock(mutex_);
  active_.erase(a->id);
  --running_;
  start_next_locked();
}

TuneManager::StopOutcome TuneManager::stop(std::int64_t id) {
  std::lock_guard lock(mutex_);
  if (auto it = active_.find(id); it != active_.end()) {
    auto pos = std::find(pending_.begin(), pending_.end(), id);
    if (pos != pending_.end()) {  // never started: nothing to keep
      pending_.erase(pos);
      active_.erase(it);
      jobs_->finish_job(id, "cancelled", db::TuneJobProgress{}, false, std::string("cancelled before it started"));
      return StopOutcome::kCancelled;
    }
    auto& a = *it->second;
    a.cancel = true;
    std::lock_guard l(a.mutex);
    if (a.status == "queued") {  // posted to the pool but not started: it will skip its search
      a.status = "cancelled";
      jobs_->finish_job(id, "cancelled", db::TuneJobProgress{}, false, std::string("cancelled before it started"));
      return StopOutcome::kCancelled;
    }
    return StopOutcome::kStopping;
  }
  return jobs_->get_job(id) ? StopOutcome::kAlreadyEnded : StopOutcome::kNotFound;
}

json TuneManager::get(std::int64_t id) {
  const auto row = jobs_->get_job(id);
  if (!row) return nullptr;
  json j = job_json(*row, true);
  std::shared_ptr<Active> a;
  {
    std::lock_guard lock(mutex_);
    if (auto it = active_.find(id); it != active_.end()) a = it->second;
  }
  if (a) {
    std::lock_guard lock(a->mutex);
    j["status"] = a->status;
    j["stop_requested"] = a->cancel.load();
    j["progress"] = {{"evaluations", a->evaluations},
                     {"budget", a->request.budget},
                     {"best_cost", std::isfinite(a->best_cost) ? json(a->best_cost) : json(nullptr)}};
    j["history"] = a->history;
    j["paper_cost"] = a->history.empty() ? json(nullptr) : json(a->history.front());
    if (a->status == "running" && a->evaluations > 0) {
      const double elapsed = std::chrono::duration<double>(Clock::now() - a->started).count();
      j["elapsed_s"] = elapsed;
      j["eta_s"] = elapsed * (a->request.budget - a->evaluations) / a->evaluations;
    }
  }
  return j;
}

json TuneManager::list() {
  json out = json::array();
  for (const auto& r : jobs_->list_jobs(100)) out.push_back(job_json(r, false));
  // Live progress for the ones still going.
  std::lock_guard lock(mutex_);
  for (auto& j : out)
    if (auto it = active_.find(j["id"].get<std::int64_t>()); it != active_.end()) {
      std::lock_guard l(it->second->mutex);
      j["status"] = it->second->status;
      j["stop_requested"] = it->second->cancel.load();
      j["progress"]["evaluations"] = it->second->evaluations;
      j["progress"]["best_cost"] = std::isfinite(it->second->best_cost) ? json(it->second->best_cost) : json(nullptr);
    }
  return out;
}

}  // namespace pealab::studies

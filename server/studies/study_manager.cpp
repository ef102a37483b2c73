#include "studies/study_manager.hpp"

#include <algorithm>
#include <cmath>

#include "studies/study_db.hpp"
#include "studies/study_runner.hpp"

namespace pealab::studies {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

struct StudyManager::Active {
  std::int64_t id = 0;
  std::shared_ptr<const pealab::json::Study> study;
  std::atomic<bool> cancel{false};
  std::atomic<std::size_t> done{0};
  Clock::time_point started = Clock::now();
  std::mutex mutex;
  std::vector<std::pair<std::size_t, double>> ranked;  // (index, rank metric) of completed points
  std::map<std::size_t, std::int64_t> run_ids;         // point -> stored run
  Outcome outcome;                                     // how the points ended (under mutex)
};

StudyManager::StudyManager(db::RunStore& store, runs::RunManager& runs, const std::string& db_path, Options options)
    : store_(store), runs_(runs), studies_(std::make_shared<db::StudyStore>(db_path)), options_(options) {
  // A read-only or full store still serves what it holds: the recovery write waits for a
  // writable start (RunStore::health() says why, and writes answer 503 meanwhile).
  try {
    if (store_.writable()) studies_->mark_interrupted();
  } catch (const std::exception&) {
  }
}

StudyManager::~StudyManager() {
  life_.end();  // waits for the tasks running now
  std::lock_guard lock(mutex_);
  for (auto& [id, a] : active_) {
    a->cancel = true;
    try {
      store_.end_study(id, "interrupted", std::string("the server stopped before the study finished"));
    } catch (const std::exception&) {  // the next start marks it interrupted
    }
  }
}

std::int64_t StudyManager::submit(std::shared_ptr<const pealab::json::Study> study) {
  {
    std::lock_guard lock(mutex_);
    if (active_.size() >= options_.max_active)
      throw runs::QueueFull(std::to_string(active_.size()) + " studies are running (at most " +
                            std::to_string(options_.max_active) + "); try later or stop one");
  }
  store_.require_room();  // DiskFull / Unavailable: nothing is created
  auto a = std::make_shared<Active>();
  a->study = study;
  a->id = studies_->create_study(study->name(), study->kind(), study->spec().dump(), spec_digest(study->spec()),
                                 static_cast<std::int64_t>(study->size()), "server");
  {
    std::lock_guard lock(mutex_);
    active_[a->id] = a;
  }
  // Tasks hold only what outlives them: the Active state, the stores and the run manager.
  db::RunStore* store = &store_;
  for (std::size_t k = 0; k < study->size(); ++k) {
    const bool queued = runs_.post_task([this, life = life_.handle(), a, k, store] {
      const runs::TaskLifeline::Visit alive(life);
      if (!alive) return;
      if (a->cancel.load()) {
        std::lock_guard lock(a->mutex);
        a->outcome.add(k, "stopped", "");
      } else {
        // Every point ends stored, failed ones with their reason; one that cannot be stored
        // still counts as failed, saying why (the study's error lists it).
        const PointResult r = run_point(*a->study, k);  // a plugin's exception: failed, its message
        std::string status = r.status, reason = r.reason;
        try {
          db::NewRun row = new_run(*a->study, k, a->study->experiment(k));
          row.study_id = a->id;
          const std::int64_t run_id = store->store_finished_run(row, metrics_result(r));
          std::lock_guard lock(a->mutex);
          a->run_ids[k] = run_id;
          const json& m = r.metrics;
          const std::string& key = a->study->rank_by();
          if (r.status == "completed" && m.is_object() && m[key].is_number()) a->ranked.emplace_back(k, m[key].get<double>());
        } catch (const std::exception& e) {
          status = "failed";
          reason = (r.reason.empty() ? "" : r.reason + "; ") + "its result could not be stored: " + e.what();
        }
        std::lock_guard lock(a->mutex);
        a->outcome.add(k, status, reason);
      }
      if (a->done.fetch_add(1) + 1 == a->study->size()) finish(a);
    });
    if (!queued) {
      a->cancel = true;
      try {
        store_.end_study(a->id, "interrupted", std::string("the server stopped before the study's points were queued"));
      } catch (const std::exception&) {
      }
      std::lock_guard lock(mutex_);
      active_.erase(a->id);
      break;
    }
  }
  return a->id;
}

void StudyManager::finish(const std::shared_ptr<Active>& a) {
  const bool stopped = a->cancel.load();
  if (!stopped && a->study->keep_traces() > 0) {
    // Keep traces of the best and worst few: run them again as ordinary (traced) runs.
    std::vector<std::pair<std::size_t, double>> ranked;
    {
      std::lock_guard lock(a->mutex);
      ranked = a->ranked;
    }
    std::sort(ranked.begin(), ranked.end(), [](auto& x, auto& y) { return x.second < y.second || (x.second == y.second && x.first < y.first); });
    std::vector<std::size_t> keep;
    const std::size_t n = std::min<std::size_t>(ranked.size(), static_cast<std::size_t>(a->study->keep_traces()));
    for (std::size_t i = 0; i < n; ++i) keep.push_back(ranked[i].first);
    for (std::size_t i = 0; i < n; ++i) keep.push_back(ranked[ranked.size() - 1 - i].first);
    std::sort(keep.begin(), keep.end());
    keep.erase(std::unique(keep.begin(), keep.end()), keep.end());
    for (std::size_t k : keep) {
      try {
        rerun_point(a->id, *a->study, static_cast<std::int64_t>(k));
      } catch (const pealab::json::ConfigError&) {
        continue;  // too long to keep its trace: it stays metrics only
      } catch (const std::exception&) {
        break;  // the run queue is full or the disk is: the remaining ones stay metrics only
      }
    }
  }
  Outcome outcome;
  {
    std::lock_guard lock(a->mutex);
    outcome = a->outcome;
  }
  {
    // No longer active before it reads as ended: whoever sees the end may delete it at once.
    std::lock_guard lock(mutex_);
    active_.erase(a->id);
  }
  try {
    store_.end_study(a->id, stopped ? "stopped" : outcome.status(), outcome.error());
  } catch (const std::exception&) {  // not stored: the next start marks it interrupted
  }
}

StudyManager::StopOutcome StudyManager::stop(std::int64_t id) {
  std::lock_guard lock(mutex_);
  if (auto it = active_.find(id); it != active_.end()) {
    it->second->cancel = true;
    return StopOutcome::kStopping;
  }
  return studies_->get_study(id) ? StopOutcome::kAlreadyEnded : StopOutcome::kNotFound;
}

db::RemoveResult StudyManager::remove(std::int64_t id) {
  {
    std::lock_guard lock(mutex_);
    if (active_.count(id)) return db::RemoveResult::kActive;
  }
  return store_.remove_study(id);
}

json StudyManager::get(std::int64_t id) {
  json j = study_json(*studies_, id);
  if (j.is_null()) return j;
  std::shared_ptr<Active> a;
  {
    std::lock_guard lock(mutex_);
    if (auto it = active_.find(id); it != active_.end()) a = it->second;
  }
  if (a) {
    const double done = static_cast<double>(a->done.load());
    const double n = static_cast<double>(a->study->size());
    const double elapsed = std::chrono::duration<double>(Clock::now() - a->started).count();
    j["progress"] = n > 0 ? done / n : 1.0;
    j["done"] = a->done.load();
    j["elapsed_s"] = elapsed;
    j["eta_s"] = done > 0 ? json(elapsed * (n - done) / done) : json(nullptr);
    if (a->cancel.load() && j["status"] == "running") j["status"] = "stopping";
  } else {
    j["done"] = j["runs"].size();
    j["eta_s"] = 0.0;
  }
  return j;
}

json StudyManager::list() {
  json out = json::array();
  for (const auto& s : studies_->list_studies(100))
    out.push_back({{"id", s.id}, {"name", s.name}, {"kind", s.kind}, {"status", s.status}, {"points", s.points},
                   {"created_at", s.created_at}, {"source", s.source}});
  return out;
}

std::optional<std::int64_t> StudyManager::rerun(std::int64_t id, std::int64_t index) {
  const auto row = studies_->get_study(id);
  if (!row || index < 0 || index >= row->points) return std::nullopt;
  const auto study = pealab::json::Study::parse_text(row->spec_json, {}, options_.presets);
  return rerun_point(id, study, index);
}

std::int64_t StudyManager::rerun_point(std::int64_t id, const pealab::json::Study& study, std::int64_t index) {
  // With its trace: the trace-size limit holds (a ConfigError names the point).
  const ExperimentConfig cfg = study.traced_experiment(static_cast<std::size_t>(index));
  std::optional<std::int64_t> old;
  for (const auto& r : studies_->study_runs(id))
    if (r.index == index) old = r.run_id;
  const std::int64_t run_id = runs_.submit(cfg, runs::Pace::kFast);
  studies_->attach_run(id, run_id, index, study.point(static_cast<std::size_t>(index)).dump());
  // The metrics-only row gives its place to the traced one (same config, same figures).
  if (old) store_.remove_run(*old);
  return run_id;
}

}  // namespace pealab::studies

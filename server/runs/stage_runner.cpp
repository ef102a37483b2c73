#include "runs/stage_runner.hpp"

#include <algorithm>
#include <ctime>
#include <future>
#include <spdlog/spdlog.h>

#include "json/experiment_json.hpp"
#include "realtime/monotonic_clock.hpp"
#include "runs/stage_session.hpp"
#include "stages/stage_fields.hpp"

namespace pealab::runs {

using Json = nlohmann::json;

namespace {

constexpr double kIdleSafeTimeoutS = 0.3;  // an idle stage's e-stop or reset waits this for its far side
using stages::fields::num;

}  // namespace

StageRunner::StageRunner(RunWriter& writer, stages::StageRegistry* registry, RealtimeSetup setup)
    : writer_(writer), registry_(registry), setup_(setup) {
  if (!registry_) return;
  for (const auto& name : registry_->names()) slots_[name] = std::make_unique<Slot>();
  // The latches a previous server left: still latched.
  try {
    latches_ = std::make_unique<db::StageEstopStore>(writer_.store().path());
    for (const auto& row : latches_->latched())
      if (registry_->find(row.stage)) registry_->set_latch(row.stage, {true, row.latched_at, row.reason, row.source});
  } catch (const std::exception& e) {
    // No latch store (a read-only database): latches live in memory only, and say so.
    latches_.reset();
    if (auto log = spdlog::get("pealab")) log->error("stages: the e-stop latch cannot be stored: {}", e.what());
  }
}

StageRunner::~StageRunner() { shutdown("server stopped"); }

StageRunner::Slot& StageRunner::slot(const std::string& stage) {
  std::lock_guard lock(slots_mutex_);
  auto it = slots_.find(stage);
  if (it == slots_.end()) throw std::invalid_argument("unknown stage '" + stage + "'");
  return *it->second;
}

stages::StageIo& StageRunner::link(const std::string& stage) {
  Slot& s = slot(stage);
  const stages::StageConfig* cfg = registry_->find(stage);
  if (!cfg) throw std::runtime_error("stage '" + stage + "' is no longer configured (removed by a reload)");
  if (!s.link) s.link = stages::make_stage_io(*cfg);
  s.link->open();  // nothing when open already
  return *s.link;
}

void StageRunner::reap_locked() {
  for (auto it = threads_.begin(); it != threads_.end();) {
    if (it->done->load()) {
      it->thread.join();
      it = threads_.erase(it);
    } else {
      ++it;
    }
  }
}

std::int64_t StageRunner::submit(const ExperimentConfig& cfg, SubmitNotes notes) {
  const std::string& name = cfg.backend.stage;
  const stages::StageConfig* stage = registry_ ? registry_->find(name) : nullptr;
  if (!stage) throw std::invalid_argument("unknown stage '" + name + "'");
  // The admin's floor for the period: below it the far side and the loop cannot keep up.
  if (cfg.dt < stage->safety.min_dt * (1.0 - 1e-12))
    throw json::ConfigError("dt", num(cfg.dt) + " s is below stage '" + name + "'s min_dt (" +
                                      num(stage->safety.min_dt) + " s, from the stages file); allowed dt >= " +
                                      num(stage->safety.min_dt) + " s");
  Slot& s = slot(name);
  std::lock_guard gate(s.gate);  // serialised with the e-stop and its reset
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw QueueFull("the server is shutting down");
    reap_locked();
  }
  if (registry_->latch(name).latched)
    throw StageUnavailable(name, 0, "stage '" + name + "' is e-stopped; POST /api/estop/reset to release it");
  if (const std::string held = registry_->held(name); !held.empty())
    throw StageUnavailable(name, registry_->holder(name), "stage '" + name + "' is held: " + held);
  if (auto busy = registry_->claim(name, 0)) throw StageBusyError(busy->stage, busy->run_id);
  std::int64_t id = 0;
  try {
    id = writer_.store().create_run(run_row(cfg, Pace::kRealtime, std::move(notes)));
  } catch (...) {
    registry_->release(name, 0);
    throw;
  }
  registry_->set_holder(name, id);
  auto run = std::make_shared<LiveRun>(id, cfg, Pace::kRealtime);
  stages::StageIo* io = nullptr;
  std::string open_error;
  try {
    io = &link(name);
  } catch (const std::exception& e) {
    open_error = e.what();
  }
  auto session = std::make_shared<StageSession>(*this, run, *stage, io, open_error);
  auto done = std::make_shared<std::atomic<bool>>(false);
  std::lock_guard lock(mutex_);
  active_[id] = run;
  threads_.push_back({run, session, std::thread([session, done] {
                        try {
                          session->run();
                        } catch (...) {  // never: the session stores its failures
                        }
                        done->store(true);
                      }),
                      done});
  return id;
}

stages::StageDiff StageRunner::reload(std::vector<stages::StageConfig> next) {
  if (!registry_) throw std::logic_error("no stages registry");
  // Every gate, in the map's (name) order; nothing else holds two gates, so this cannot deadlock.
  std::vector<std::pair<std::string, Slot*>> all;
  {
    std::lock_guard lock(slots_mutex_);
    for (auto& [name, s] : slots_) all.emplace_back(name, s.get());
  }
  std::vector<std::unique_lock<std::mutex>> gates;
  for (auto& [name, s] : all) gates.emplace_back(s->gate);
  std::lock_guard lock(mutex_);
  if (stopping_) throw ReloadRefused("the server is shutting down");
  reap_locked();
  if (!active_.empty()) {
    const auto& [id, run] = *active_.begin();
    throw ReloadRefused("run " + std::to_string(id) + " holds stage '" + run->stage() +
                        "' (a reload waits until no run holds a stage: stop it or let it end)");
  }
  if (!threads_.empty())
    throw ReloadRefused("the thread of run " + std::to_string(threads_.front().run->id()) + " on stage '" +
                        threads_.front().run->stage() + "' has not ended yet (its controller has not returned)");
  for (const auto& name : registry_->names()) {
    if (const std::string held = registry_->held(name); !held.empty())
      throw ReloadRefused("stage '" + name + "' is held: " + held);
    if (const std::int64_t h = registry_->holder(name); h != 0)
      throw ReloadRefused(h > 0 ? "run " + std::to_string(h) + " holds stage '" + name + "'"
                                : "a run is being created on stage '" + name + "'");
  }
  stages::StageDiff d = registry_->replace(std::move(next));
  // A changed or removed stage's link points at the old address or device: close it (under its
  // gate); the next use opens the one configured now.
  for (auto& [name, s] : all)
    if (std::find(d.changed.begin(), d.changed.end(), name) != d.changed.end() ||
        std::find(d.removed.begin(), d.removed.end(), name) != d.removed.end())
      s->link.reset();
  {
    std::lock_guard slots(slots_mutex_);
    for (const auto& name : d.added)
      if (!slots_.count(name)) slots_[name] = std::make_unique<Slot>();
  }
  // A stage that comes back (or is added under a latched name) is latched as stored.
  if (latches_) {
    try {
      for (const auto& row : latches_->latched())
        if (std::find(d.added.begin(), d.added.end(), row.stage) != d.added.end())
          registry_->set_latch(row.stage, {true, row.latched_at, row.reason, row.source});
    } catch (const std::exception& e) {
      if (auto log = spdlog::get("pealab")) log->error("stages: the stored e-stop latches cannot be read: {}", e.what());
    }
  }
  return d;
}

void StageRunner::finished(const std::shared_ptr<LiveRun>& run) {
  {
    std::lock_guard lock(mutex_);
    active_.erase(run->id());
  }
  if (registry_) registry_->release(run->stage(), run->id());
}

std::shared_ptr<LiveRun> StageRunner::find(std::int64_t id) const {
  std::lock_guard lock(mutex_);
  auto it = active_.find(id);
  return it == active_.end() ? nullptr : it->second;
}

std::size_t StageRunner::running() const {
  std::lock_guard lock(mutex_);
  return active_.size();
}

std::vector<std::pair<std::int64_t, std::string>> StageRunner::active() const {
  std::lock_guard lock(mutex_);
  std::vector<std::pair<std::int64_t, std::string>> out;
  for (const auto& [id, run] : active_) out.emplace_back(id, run->stage());
  return out;
}

StopOutcome StageRunner::stop(std::int64_t id, const std::string& reason) {
  auto run = find(id);
  if (!run) return StopOutcome::kNotFound;
  if (run->state() == LiveState::kDone) return StopOutcome::kAlreadyEnded;  // stored; its stage still held
  run->request_stop(reason);
  return StopOutcome::kStopping;
}

void StageRunner::latch(const std::string& stage, const std::string& reason, const std::string& source,
                        const std::string& at) {
  const stages::EstopLatch old = registry_->latch(stage);
  if (old.latched) return;  // the first e-stop's time and reason stay
  if (latches_) {
    try {
      latches_->latch({stage, at, reason, source});
    } catch (const std::exception& e) {
      if (auto log = spdlog::get("pealab")) log->error("stages: the e-stop latch of {} was not stored: {}", stage, e.what());
    }
  }
  registry_->set_latch(stage, {true, at, reason, source});
}

Json StageRunner::estop(const std::string& source, std::chrono::milliseconds ack) {
  const std::string at = stages::iso_time(std::chrono::system_clock::now());
  Json entry = {{"source", source}, {"at", at}, {"stages", Json::array()}};
  if (!registry_) return entry;
  // Every stage at once, each under its own gate: latch (stored), then its run or its link.
  struct Result {
    Json action;
    std::shared_ptr<LiveRun> run;
  };
  std::vector<std::future<Result>> work;
  const auto names = registry_->names();
  for (const auto& name : names) {
    work.push_back(std::async(std::launch::async, [this, name, &source, &at]() -> Result {
      Slot& s = slot(name);
      std::lock_guard gate(s.gate);
      if (!registry_->find(name))  // removed by a reload that took the gate first
        return {Json{{"stage", name}, {"run_id", nullptr}, {"latched", false}, {"action", "removed by a reload"},
                     {"confirmed", true}},
                nullptr};
      latch(name, "emergency stop", source, at);
      Json a = {{"stage", name}, {"run_id", nullptr}, {"latched", true}};
      const std::int64_t holder = registry_->holder(name);
      if (const std::string held = registry_->held(name); !held.empty()) {
        // A supervisor owns the link (a controller that did not return): it is ramping down.
        a["run_id"] = holder > 0 ? Json(holder) : Json(nullptr);
        a["action"] = "held: " + held;
        a["confirmed"] = false;
        return {std::move(a), nullptr};
      }
      if (auto run = holder > 0 ? find(holder) : nullptr) {
        run->request_estop();
        writer_.record_event(*run, std::nullopt, "estop", {{"reason", "emergency stop"}, {"source", source}});
        a["run_id"] = run->id();
        a["action"] = "run faulted: ramping to safe_u";
        return {std::move(a), run};
      }
      // Idle: safe_u over the stage's own link, while the gate keeps any run from starting.
      try {
        stages::StageIo& io = link(name);  // throws when the stage is gone
        const auto answer = io.hold_safe(registry_->find(name)->safety.safe_u, kIdleSafeTimeoutS);
        a["action"] = answer ? "safe_u commanded" : "unreachable: no answer to the safe command within 0.3 s";
        a["confirmed"] = answer.has_value();
      } catch (const std::exception& e) {
        a["action"] = std::string("unreachable: ") + e.what();
        a["confirmed"] = false;
      }
      return {std::move(a), nullptr};
    }));
  }
  std::vector<Result> results;
  for (auto& w : work) results.push_back(w.get());
  // The loops acknowledge at their next sample; a loop that does not is said so.
  const auto until = std::chrono::steady_clock::now() + ack;
  for (auto& r : results) {
    if (r.run) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(until - std::chrono::steady_clock::now());
      r.action["confirmed"] = r.run->wait_acknowledged(std::max(left, std::chrono::milliseconds(0)));
      if (!r.action["confirmed"].get<bool>() && !registry_->held(r.run->stage()).empty())
        r.action["action"] = "held: " + registry_->held(r.run->stage());
    }
    entry["stages"].push_back(std::move(r.action));
  }
  registry_->record_estop(entry);
  return entry;
}

std::pair<Json, bool> StageRunner::reset_estop(const std::string& stage) {
  Json out = Json::array();
  bool all = true;
  if (!registry_) {
    if (!stage.empty()) throw json::ConfigError("stage", "unknown stage '" + stage + "' (no stages are configured)");
    return {{{"stages", out}}, true};
  }
  std::vector<std::string> names;
  if (!stage.empty()) {
    if (!registry_->find(stage)) {
      std::string list;
      for (const auto& n : registry_->names()) list += (list.empty() ? "" : ", ") + n;
      throw json::ConfigError("stage", "unknown stage '" + stage + "' (configured: " + list + ")");
    }
    names.push_back(stage);
  } else {
    for (const auto& n : registry_->names())
      if (registry_->latch(n).latched) names.push_back(n);
  }
  for (const auto& name : names) {
    Slot& s = slot(name);
    std::lock_guard gate(s.gate);
    Json r = {{"stage", name}};
    const auto refuse = [&](const std::string& why) {
      r["released"] = false;
      r["reason"] = why;
      all = false;
    };
    if (!registry_->find(name)) {
      refuse("no longer configured (removed by a reload)");
    } else if (!registry_->latch(name).latched) {
      r["released"] = true;
      r["reason"] = "not latched";
    } else if (const std::int64_t h = registry_->holder(name); h != 0) {
      refuse("run " + std::to_string(h) + " still holds the stage (it is ramping to safe_u); reset when it has ended");
    } else if (const std::string held = registry_->held(name); !held.empty()) {
      refuse("held: " + held);
    } else {
      // Released only once the far side reports no fault (estop_latch: a reset re-enables only
      // after the fault has cleared). It is re-armed at safe_u (a begin there clears what it
      // latched itself, e.g. a tripped watchdog), asked for its flags as a run would see them,
      // then held safe again: what it still reports then is a fault that has not cleared.
      const double safe_u = registry_->find(name)->safety.safe_u;
      std::optional<stages::IoSample> a;
      std::string error;
      try {
        stages::StageIo& io = link(name);
        io.begin(0, safe_u, 1e-3);
        const stages::IoSample s0 = io.read(0, realtime::monotonic_ns());
        a = io.hold_safe(safe_u, kIdleSafeTimeoutS);
        if (a && s0.far_fault) a->far_fault = s0.far_fault;
      } catch (const std::exception& e) {
        error = e.what();
      }
      if (!error.empty()) {
        refuse("the far side did not answer (" + error + "): it cannot confirm safe_u");
      } else if (!a) {
        refuse("the far side did not confirm the safe command within 0.3 s: it cannot confirm safe_u");
      } else if (a->far_fault) {
        // (A reading at the ADC's rail is no fault here: at safe_u a stage may rest at its
        // sensor's rail; a run that measures there faults.)
        refuse(std::string("the far side still reports a fault: ") + a->far_fault);
      } else {
        if (latches_) latches_->release(name);  // stored first: a crash now leaves it latched, never the reverse
        registry_->set_latch(name, {});
        r["released"] = true;
      }
    }
    out.push_back(std::move(r));
  }
  Json answer = {{"stages", out}};
  if (!all) {
    std::string why;
    for (const auto& r : out)
      if (!r["released"].get<bool>())
        why += (why.empty() ? "" : "; ") + std::string("stage '") + r["stage"].get<std::string>() + "' stays e-stopped: " +
               r["reason"].get<std::string>();
    answer["error"] = why;
  }
  return {answer, all};
}

void StageRunner::begin_shutdown(const std::string& reason) {
  std::vector<std::shared_ptr<LiveRun>> runs;
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    stop_reason_ = reason;
    for (auto& [id, r] : active_) runs.push_back(r);
    for (auto& t : threads_) t.session->shutting_down();
  }
  for (auto& r : runs) r->request_stop(reason);
}

int StageRunner::finish_shutdown(std::chrono::steady_clock::time_point deadline) {
  std::vector<Thread> threads;
  {
    std::lock_guard lock(mutex_);
    threads.swap(threads_);
  }
  int left = 0;
  for (auto& t : threads) {
    while (!t.done->load() && std::chrono::steady_clock::now() < deadline)
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    if (t.done->load()) {
      t.thread.join();
      continue;
    }
    // A controller that does not return holds this thread; its supervisor has taken the stage
    // safe (or is doing so): let it finish, then leave the thread behind.
    const auto ns_left = std::chrono::duration_cast<std::chrono::nanoseconds>(deadline - std::chrono::steady_clock::now());
    t.session->wait_supervisor(realtime::monotonic_ns() + std::max<std::int64_t>(ns_left.count(), 500'000'000));
    t.thread.detach();  // its lambda keeps the session alive
    ++left;
  }
  std::vector<Slot*> all;
  {
    std::lock_guard lock(slots_mutex_);
    for (auto& [name, s] : slots_) all.push_back(s.get());
  }
  for (Slot* s : all) {
    std::lock_guard gate(s->gate);
    if (s->link && left == 0) s->link->close();
  }
  return left;
}

int StageRunner::shutdown(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && threads_.empty()) return 0;
  }
  begin_shutdown(reason);
  return finish_shutdown(std::chrono::steady_clock::now() + std::chrono::seconds(3));
}

}  // namespace pealab::runs

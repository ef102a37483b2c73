#include "runs/live_run.hpp"

#include "control/controller.hpp"

namespace pealab::runs {

using Json = nlohmann::json;

ParamResult refused(ParamResult::Outcome o, std::string message, std::string field) {
  ParamResult r;
  r.outcome = o;
  r.message = std::move(message);
  r.field = std::move(field);
  return r;
}

Json params_json(const Controller& c) {
  Json p = Json::object();
  const auto schema = c.schema();
  const auto values = c.params();
  for (std::size_t i = 0; i < schema.size() && i < values.size(); ++i) p[std::string(schema[i].name)] = values[i];
  return p;
}

LiveRun::LiveRun(std::int64_t id, ExperimentConfig cfg, Pace pace, Summarizer summarize)
    : id_(id), pace_(pace), cfg_(std::move(cfg)), summarize_(std::move(summarize)) {
  // The gains readers see before the run starts: the config's, or the controller's defaults.
  if (const ControllerInfo* info = find_controller(cfg_.controller.type)) {
    const auto values = cfg_.controller.params.empty() ? default_params(*info) : cfg_.controller.params;
    for (std::size_t i = 0; i < info->schema.size() && i < values.size(); ++i)
      params_[std::string(info->schema[i].name)] = values[i];
  }
}

std::string LiveRun::status() const {
  std::lock_guard lock(mutex_);
  return status_;
}

void LiveRun::mark_ending(const std::string& status) {
  std::lock_guard lock(mutex_);
  ending_status_ = status;
}

std::string LiveRun::ended_as() const {
  std::lock_guard lock(mutex_);
  if (final_) return status_;
  return ending_status_;
}

std::size_t LiveRun::events_since(std::size_t from, std::vector<LiveEvent>& out) const {
  std::lock_guard lock(mutex_);
  for (std::size_t i = from; i < events_.size(); ++i) out.push_back(events_[i]);
  return events_.size();
}

Json LiveRun::params() const {
  std::lock_guard lock(mutex_);
  return params_;
}

std::optional<LiveRun::Final> LiveRun::final_result() const {
  std::lock_guard lock(mutex_);
  return final_;
}

Json LiveRun::live_timing() const {
  std::lock_guard lock(mutex_);
  return live_timing_;
}

void LiveRun::request_stop(const std::string& reason) {
  {
    std::lock_guard lock(mutex_);
    stop_reason_ = reason;
  }
  stop_requested_.store(true, std::memory_order_release);
}

std::string LiveRun::stop_reason() const {
  std::lock_guard lock(mutex_);
  return stop_reason_;
}

bool LiveRun::wait_acknowledged(std::chrono::milliseconds timeout) const {
  std::unique_lock lock(mutex_);
  return ack_cv_.wait_for(lock, timeout, [&] { return acked_.load(std::memory_order_acquire); });
}

LiveRun::Enqueued LiveRun::enqueue_change(PendingChange change) {
  std::lock_guard lock(mutex_);
  if (state_.load(std::memory_order_relaxed) != LiveState::kRunning || final_) return Enqueued::kNotRunning;
  if (pending_.size() >= kMaxPending) return Enqueued::kBusy;
  pending_.push_back(std::move(change));
  return Enqueued::kOk;
}

void LiveRun::attach(std::unique_ptr<Experiment> experiment) {
  experiment_ = std::move(experiment);
  const auto& tr = experiment_->trace();
  names_ = tr.channels();
  columns_.clear();
  for (std::size_t i = 0; i < names_.size(); ++i) columns_.push_back(tr.channel(i).data());
}

void LiveRun::set_running(Json params) {
  {
    std::lock_guard lock(mutex_);
    status_ = "running";
    params_ = std::move(params);
  }
  state_.store(LiveState::kRunning, std::memory_order_release);
}

std::vector<PendingChange> LiveRun::take_pending(bool try_only) {
  std::vector<PendingChange> batch;
  std::unique_lock lock(mutex_, std::defer_lock);
  if (try_only) {
    if (!lock.try_lock()) return batch;  // contended: next chunk
  } else {
    lock.lock();
  }
  batch.swap(pending_);
  return batch;
}

std::optional<PendingChange> LiveRun::pop_pending() {
  std::lock_guard lock(mutex_);
  if (pending_.empty()) return std::nullopt;
  PendingChange c = std::move(pending_.front());
  pending_.erase(pending_.begin());
  return c;
}

void LiveRun::set_params(Json params) {
  std::lock_guard lock(mutex_);
  params_ = std::move(params);
}

void LiveRun::merge_params(const Json& applied) {
  std::lock_guard lock(mutex_);
  for (auto it = applied.begin(); it != applied.end(); ++it) params_[it.key()] = it.value();
}

void LiveRun::add_event(LiveEvent event, std::size_t cap) {
  std::lock_guard lock(mutex_);
  // The live list is capped like the stored one (the store counts what it drops).
  if (event.kind == "status" || event.kind == "stop" || event.kind == "estop" || events_.size() < cap)
    events_.push_back(std::move(event));
}

void LiveRun::set_live_timing(Json timing) {
  std::lock_guard lock(mutex_);
  live_timing_ = std::move(timing);
}

void LiveRun::acknowledge() noexcept {
  {
    std::lock_guard lock(mutex_);
    acked_.store(true, std::memory_order_release);
  }
  ack_cv_.notify_all();
}

std::vector<PendingChange> LiveRun::finish(Final final) {
  std::vector<PendingChange> pending;
  {
    std::lock_guard lock(mutex_);
    status_ = final.status;
    final_ = std::move(final);
    pending.swap(pending_);
    acked_.store(true, std::memory_order_release);  // an ended run has seen every request
  }
  state_.store(LiveState::kDone, std::memory_order_release);
  ack_cv_.notify_all();
  return pending;
}

}  // namespace pealab::runs

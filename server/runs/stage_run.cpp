// Runs on a hardware stage (RunManager's stage half): one thread per run, which sets the run up,
// drives it on a RealtimeLoop (the same Experiment::advance(1) per sample as the simulator), then
// ramps the stage to safe_u on the same loop and stores the run with its timing figures.
//
// Only the loop's thread touches the Experiment while it runs. What reaches it from other threads
// goes through atomics: stop and e-stop flags, and a single-slot parameter mailbox filled by this
// run's supervisor thread (which also publishes live timing and link state). The loop body never
// allocates, locks, logs, or calls the database or JSON.
#include <algorithm>
#include <array>
#include <atomic>
#include <boost/asio/post.hpp>
#include <cmath>
#include <ctime>
#include <future>
#include <spdlog/spdlog.h>

#include "control/controller.hpp"
#include "realtime/realtime_loop.hpp"
#include "runs/run_manager.hpp"
#include "stages/hardware_stage.hpp"

namespace pealab::runs {

using Json = nlohmann::json;

namespace {

std::int64_t now_ns() noexcept {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

// A live histogram the loop fills (single writer, relaxed stores) and the supervisor reads: 2 us
// bins to 2 ms, the last bin collects the rest, plus the exact maximum. The stored figures come
// from RealtimeLoop's own finer histograms; these only feed the live Timing panel.
struct LiveHistogram {
  static constexpr std::size_t kBins = 1000;
  static constexpr double kBinUs = 2.0;
  std::array<std::atomic<std::int64_t>, kBins + 1> bins{};
  std::atomic<std::int64_t> count{0}, max_ns{0};

  void add(std::int64_t ns) noexcept {
    if (ns < 0) ns = 0;
    const auto b = std::min<std::size_t>(kBins, static_cast<std::size_t>(static_cast<double>(ns) / (kBinUs * 1e3)));
    bins[b].store(bins[b].load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
    if (ns > max_ns.load(std::memory_order_relaxed)) max_ns.store(ns, std::memory_order_relaxed);
    count.store(count.load(std::memory_order_relaxed) + 1, std::memory_order_relaxed);
  }
  Json percentiles() const {
    const std::int64_t n = count.load(std::memory_order_relaxed);
    const double mx = static_cast<double>(max_ns.load(std::memory_order_relaxed)) / 1e3;
    if (n == 0) return {{"p50", 0.0}, {"p99", 0.0}, {"max", 0.0}};
    const auto at = [&](double q) {
      const auto want = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(n)));
      std::int64_t seen = 0;
      for (std::size_t b = 0; b <= kBins; ++b) {
        seen += bins[b].load(std::memory_order_relaxed);
        if (seen >= want) return std::min(mx, (static_cast<double>(b) + 0.5) * kBinUs);
      }
      return mx;
    };
    return {{"p50", at(0.50)}, {"p99", at(0.99)}, {"max", mx}};
  }
  // Counts per bin up to the last non-empty one (at most 200 bins of the live view).
  Json histogram() const {
    Json counts = Json::array();
    std::size_t last = 0;
    for (std::size_t b = 0; b <= kBins; ++b)
      if (bins[b].load(std::memory_order_relaxed)) last = b;
    for (std::size_t b = 0; b <= std::min<std::size_t>(last, 199); ++b) counts.push_back(bins[b].load(std::memory_order_relaxed));
    return {{"bin_us", kBinUs}, {"counts", counts}};
  }
};

struct LiveFigures {
  LiveHistogram wake, exec, round_trip;
};

// The single-slot mailbox of live parameter changes: the supervisor fills it (state 0 -> 1), the
// loop applies it between two samples (1 -> 2), the supervisor reports and empties it (2 -> 0).
struct ParamMailbox {
  static constexpr std::size_t kMax = 64;
  std::atomic<int> state{0};
  std::size_t n = 0;
  std::array<std::size_t, kMax> index{};
  std::array<double, kMax> value{}, old{};
  std::array<bool, kMax> ok{};
  double t = 0.0;
};

Json params_of(const Controller& c) {
  Json p = Json::object();
  const auto schema = c.schema();
  const auto values = c.params();
  for (std::size_t i = 0; i < schema.size() && i < values.size(); ++i) p[std::string(schema[i].name)] = values[i];
  return p;
}

// The stored `timing` of a stage run: RealtimeLoop's figures plus the link's counters.
Json timing_json(const realtime::TimingReport& r, const stages::IoCounters& io, const stages::HardwareStage& hw,
                 std::int64_t run_samples, double dt, const std::vector<std::string>& extra_notes) {
  const auto pct = [](const realtime::Percentiles& p) { return Json{{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}}; };
  Json notes = Json::array();
  for (const auto& n : r.setup_notes) notes.push_back(n);
  for (const auto& n : extra_notes) notes.push_back(n);
  // Trailing empty bins carry nothing: cut them (the last bin still collects the rest when used).
  std::size_t last = 0;
  for (std::size_t i = 0; i < r.wake_latency_histogram.size(); ++i)
    if (r.wake_latency_histogram[i]) last = i + 1;
  Json counts = Json::array();
  for (std::size_t i = 0; i < last; ++i) counts.push_back(r.wake_latency_histogram[i]);
  return {{"wake_latency_us", pct(r.wake_latency_us)},
          {"exec_us", pct(r.exec_us)},
          {"round_trip_us", pct(r.round_trip_us)},
          {"overruns", r.overruns},
          {"lost", io.lost},
          {"late", io.late},
          {"sent", io.sent},
          {"received", io.received},
          {"samples", r.samples},
          {"run_samples", run_samples},
          {"period_us", dt * 1e6},
          {"clamped", hw.clamped()},
          {"slewed", hw.slewed()},
          {"histogram", {{"bin_us", r.histogram_bin_us}, {"counts", counts}}},
          {"setup_notes", notes}};
}

}  // namespace

std::int64_t RunManager::submit_stage(const ExperimentConfig& cfg) {
  if (!registry_ || !registry_->find(cfg.backend.stage))
    throw std::invalid_argument("unknown stage '" + cfg.backend.stage + "'");
  {
    std::lock_guard lock(mutex_);
    if (stopping_) throw QueueFull("the server is shutting down");
    // Reap the threads of finished stage runs.
    for (auto it = stage_threads_.begin(); it != stage_threads_.end();) {
      if (it->done->load()) {
        it->thread.join();
        it = stage_threads_.erase(it);
      } else {
        ++it;
      }
    }
  }
  if (auto busy = registry_->claim(cfg.backend.stage, 0)) throw StageBusyError(busy->stage, busy->run_id);
  std::int64_t id = 0;
  try {
    id = store_.create_run(run_row(cfg, Pace::kRealtime));
  } catch (...) {
    registry_->release(cfg.backend.stage, 0);
    throw;
  }
  registry_->set_holder(cfg.backend.stage, id);
  auto run = make_run(id, cfg, Pace::kRealtime);
  auto done = std::make_shared<std::atomic<bool>>(false);
  {
    std::lock_guard lock(mutex_);
    active_[id] = run;
    ++running_;
    stage_threads_.push_back({std::thread([this, run, done] {
                                execute_stage(run);
                                {
                                  std::lock_guard lock(mutex_);
                                  --running_;
                                  active_.erase(run->id());
                                }
                                registry_->release(run->stage(), run->id());
                                done->store(true);
                              }),
                              done});
  }
  return id;
}

void RunManager::execute_stage(const std::shared_ptr<LiveRun>& run_ptr) {
  LiveRun& run = *run_ptr;
  const ExperimentConfig& cfg = run.config();
  const stages::StageConfig& stage = *registry_->find(cfg.backend.stage);
  auto log = spdlog::get("pealab");

  // The real-time thread and its setup (mlockall faults in every page) come before the far side
  // is told to begin: its watchdog counts from then.
  realtime::RealtimeOptions ro;
  ro.dt_s = cfg.dt;
  ro.lock_memory = rt_setup_.lock_memory;
  ro.fifo_priority = rt_setup_.priority;
  ro.cpu = rt_setup_.cpu;
  ro.max_consecutive_overruns = cfg.realtime.max_consecutive_overruns;
  realtime::RealtimeLoop loop(ro);
  try {
    loop.prepare();
  } catch (const std::exception& e) {
    finish_without_result(run, "failed", std::string("stage '") + stage.name + "': no real-time thread: " + e.what());
    return;
  }

  // Setup: open the link or device, start the far side at the hold voltage, build the run.
  stages::HardwareStage* hw = nullptr;
  try {
    auto io = stages::make_stage_io(stage);
    io->open();
    auto backend = std::make_unique<stages::HardwareStage>(std::move(io), stage.safety, cfg.dt);
    hw = backend.get();
    run.experiment_ = std::make_unique<Experiment>(cfg, std::move(backend));  // reset() -> StageIo::begin
  } catch (const std::exception& e) {
    registry_->set_link(stage.name, "lost", false);
    finish_without_result(run, "failed", "stage '" + stage.name + "': " + e.what());
    return;
  }
  Experiment& exp = *run.experiment_;
  registry_->set_link(stage.name, "up", true);
  const auto& tr = exp.trace();
  run.names_ = tr.channels();
  for (std::size_t i = 0; i < run.names_.size(); ++i) run.columns_.push_back(tr.channel(i).data());
  {
    std::lock_guard lock(run.mutex_);
    run.status_ = "running";
    run.params_ = params_of(exp.controller());
  }
  run.state_.store(LiveState::kRunning, std::memory_order_release);
  bool started = false;
  try {
    started = store_.start_run(run.id());
  } catch (const std::exception&) {
  }

  auto figures = std::make_unique<LiveFigures>();
  ParamMailbox box;
  std::atomic<bool> loop_done{false};
  const std::atomic<bool> never{false};
  const auto dt_ns = static_cast<std::int64_t>(std::llround(cfg.dt * 1e9));
  // The measurement of a sample is waited for until shortly before the period ends, leaving time
  // for the controller and the command (a fifth of the period, at least 20 us). A sample that
  // starts late (this thread was preempted; the loop catches up) still gets the same window from
  // its actual start: a link loss is the far side not answering, never our own lateness.
  const std::int64_t margin_ns = std::max<std::int64_t>(dt_ns / 5, 20'000);
  std::int64_t window_ns = std::max<std::int64_t>(dt_ns - margin_ns, 20'000);
  // A udp stage's `reply_timeout` longer than that is the admin's choice of overruns over lost
  // samples (e.g. a lockstep emulator on a loaded machine): each sample then waits that long.
  if (stage.backend == "udp" && stage.udp.reply_timeout_s > 0)
    window_ns = std::max(window_ns, static_cast<std::int64_t>(std::llround(stage.udp.reply_timeout_s * 1e9)));
  bool ramping = false;
  if (!started) exp.fault("the run was no longer queued");

  // The loop body: the same advance(1) as the simulator, between the mailbox, the flags and the ramp.
  const realtime::RealtimeLoop::Body body = [&](std::int64_t, std::int64_t deadline, std::int64_t& rtt) {
    const std::int64_t t0 = now_ns();
    figures->wake.add(t0 - (deadline - dt_ns));
    const std::int64_t read_until = std::max(deadline - margin_ns, t0 + window_ns);
    if (ramping) {
      hw->set_deadline(read_until);
      const bool done = hw->ramp_step();
      rtt = hw->last_round_trip_ns();
      if (rtt >= 0) figures->round_trip.add(rtt);
      figures->exec.add(now_ns() - t0);
      return done ? realtime::Tick::kDone : realtime::Tick::kContinue;
    }
    if (box.state.load(std::memory_order_acquire) == 1) {
      auto& c = exp.controller();
      for (std::size_t i = 0; i < box.n; ++i) {
        box.old[i] = c.params()[box.index[i]];
        box.ok[i] = c.set_param(box.index[i], box.value[i]);
      }
      box.t = exp.time();
      box.state.store(2, std::memory_order_release);
    }
    if (run.estop_requested()) hw->request_fault("emergency stop");
    if (run.stop_requested()) exp.stop();
    if (exp.status() == RunStatus::kRunning) {
      hw->set_deadline(read_until);
      exp.advance(1);
      run.published_.store(exp.steps_done(), std::memory_order_release);
      rtt = hw->last_round_trip_ns();
      if (rtt >= 0) figures->round_trip.add(rtt);
    }
    if (exp.status() != RunStatus::kRunning) {
      ramping = true;  // from the next sample on: ramp to safe_u on this same loop
      hw->ramp_to_safe();
    }
    figures->exec.add(now_ns() - t0);
    return realtime::Tick::kContinue;
  };

  // The supervisor: feeds the mailbox, reports applied changes, publishes live timing and link
  // state, ~20 times a second. Never on the loop's thread.
  std::thread supervisor([&] {
    PendingChange current;
    bool holding = false;
    std::int64_t last_contact = -1;
    int tick = 0;
    while (!loop_done.load(std::memory_order_acquire)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
      if (box.state.load(std::memory_order_acquire) == 2) {
        const auto schema = exp.controller().schema();
        Json applied = Json::object();
        for (std::size_t i = 0; i < box.n; ++i) {
          if (!box.ok[i]) continue;
          const std::string name(schema[box.index[i]].name);
          applied[name] = box.value[i];
          record_event(run, box.t, "param", {{"name", name}, {"value", box.value[i]}, {"old", box.old[i]}});
        }
        {
          std::lock_guard lock(run.mutex_);
          Json p = run.params_;
          for (auto it = applied.begin(); it != applied.end(); ++it) p[it.key()] = it.value();
          run.params_ = std::move(p);
        }
        ParamResult res;
        res.applied = applied;
        res.t = box.t;
        boost::asio::post(db_writer_, [done = std::move(current.done), res = std::move(res)] { done(res); });
        holding = false;
        box.state.store(0, std::memory_order_release);
      }
      if (!holding && box.state.load(std::memory_order_acquire) == 0) {
        std::lock_guard lock(run.mutex_);
        if (!run.pending_.empty()) {
          current = std::move(run.pending_.front());
          run.pending_.erase(run.pending_.begin());
          box.n = std::min(current.values.size(), ParamMailbox::kMax);
          for (std::size_t i = 0; i < box.n; ++i) {
            box.index[i] = current.values[i].first;
            box.value[i] = current.values[i].second;
          }
          holding = true;
          box.state.store(1, std::memory_order_release);
        }
      }
      if (++tick % 5 == 0) {  // ~4 times a second
        Json live = {{"live", true},
                     {"wake_latency_us", figures->wake.percentiles()},
                     {"exec_us", figures->exec.percentiles()},
                     {"round_trip_us", figures->round_trip.percentiles()},
                     {"overruns", loop.overruns()},
                     {"lost", hw->lost()},
                     {"samples", loop.samples_done()},
                     {"period_us", cfg.dt * 1e6},
                     {"clamped", hw->clamped()},
                     {"slewed", hw->slewed()},
                     {"histogram", figures->wake.histogram()}};
        {
          std::lock_guard lock(run.mutex_);
          run.live_timing_ = std::move(live);
        }
        const std::int64_t contact = hw->last_contact_sample();
        registry_->set_link(stage.name, hw->fault_reason() && contact == last_contact ? "lost" : "up",
                            contact != last_contact);
        last_contact = contact;
      }
    }
    if (holding)  // the loop ended before it took the change
      boost::asio::post(db_writer_, [done = std::move(current.done)] {
        ParamResult res;
        res.outcome = ParamResult::Outcome::kNotRunning;
        res.message = "the run ended before the change was applied";
        done(std::move(res));
      });
  });

  std::vector<std::string> notes;
  realtime::TimingReport report;
  try {
    const realtime::LoopEnd end = loop.run(body, never);
    report = loop.report();
    if (end == realtime::LoopEnd::kOverruns) {
      // The overrun policy ended the loop: fault the run, then ramp on a fresh loop of the same setup.
      exp.fault("too many consecutive overruns (realtime.max_consecutive_overruns)");
      notes.push_back("the loop stopped after " + std::to_string(ro.max_consecutive_overruns) +
                      " consecutive overruns; the ramp to safe_u ran on a new loop");
      if (!ramping) {
        ramping = true;
        hw->ramp_to_safe();
      }
      ro.max_consecutive_overruns = 0;
      realtime::RealtimeLoop ramp_loop(ro);
      ramp_loop.run(body, never);
    }
  } catch (const std::exception& e) {
    // The loop could not run (or its body threw): fault and ramp from this thread, paced by sleeps.
    exp.fault("the real-time loop failed");
    notes.push_back(std::string("the real-time loop failed: ") + e.what() + "; ramped to safe_u from the run thread");
    if (!ramping) hw->ramp_to_safe();
    std::int64_t next = now_ns();
    for (bool done = false; !done;) {
      next += dt_ns;
      hw->set_deadline(next - margin_ns);
      done = hw->ramp_step();
      timespec ts{static_cast<time_t>(next / 1'000'000'000), static_cast<long>(next % 1'000'000'000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
  }
  loop_done.store(true, std::memory_order_release);
  supervisor.join();
  const stages::IoCounters io = hw->io().counters();
  hw->io().close();
  registry_->set_link(stage.name, hw->fault_reason() && std::string(hw->fault_reason()).rfind("link lost", 0) == 0 ? "lost" : "idle",
                      false);

  // Outside the loop now: events, logs, the result.
  for (const auto& n : report.setup_notes)
    if (log) log->warn("stage run={} stage={} realtime setup: {}", run.id(), stage.name, n);
  const RunStatus st = exp.status();
  std::optional<std::string> reason;
  std::string status = to_string(st);
  if (st == RunStatus::kFaulted || st == RunStatus::kDiverged) {
    reason = exp.divergence_reason();
    // A diverging controller on hardware is a fault too: the stage was taken to safe_u.
    status = "faulted";
  } else if (st == RunStatus::kStopped) {
    std::lock_guard lock(run.mutex_);
    reason = run.stop_reason_;
  }
  if (st == RunStatus::kStopped) record_event(run, exp.time(), "stop", {{"reason", *reason}});
  if (status == "faulted") record_event(run, exp.time(), "warning", {{"message", "faulted: " + *reason}});
  Json timing = timing_json(report, io, *hw, exp.steps_done(), cfg.dt, notes);
  timing["ramp"] = {{"safe_u", stage.safety.safe_u}, {"ramp_time", stage.safety.ramp_time}, {"u_final", hw->last_output()}};
  store_result(run, exp, status, reason, std::move(timing));
}

Json RunManager::estop(const std::string& source) {
  Json actions = Json::array();
  std::vector<std::shared_ptr<LiveRun>> runs;
  {
    std::lock_guard lock(mutex_);
    for (auto& [id, r] : active_)
      if (r->on_stage()) runs.push_back(r);
  }
  std::vector<std::string> held;
  for (auto& r : runs) {
    r->request_estop();
    held.push_back(r->stage());
    record_event(*r, std::nullopt, "estop", {{"reason", "emergency stop"}, {"source", source}});
    actions.push_back({{"stage", r->stage()}, {"run_id", r->id()}, {"action", "run faulted: ramping to safe_u"}});
  }
  if (registry_) {
    // Idle stages: command safe_u if they answer (in parallel, each bounded by its link's timeout).
    std::vector<std::pair<std::string, std::future<std::string>>> idle;
    for (const auto& name : registry_->names()) {
      if (std::find(held.begin(), held.end(), name) != held.end() || registry_->holder(name) != 0) continue;
      const stages::StageConfig cfg = *registry_->find(name);
      idle.emplace_back(name, std::async(std::launch::async, [cfg] {
                          try {
                            auto io = stages::make_stage_io(cfg);
                            io->open();
                            io->begin(0, cfg.safety.safe_u, 1e-3);
                            io->write(0, cfg.safety.safe_u);
                            io->close();
                            return std::string("safe_u commanded");
                          } catch (const std::exception& e) {
                            return std::string("unreachable: ") + e.what();
                          }
                        }));
    }
    for (auto& [name, f] : idle) actions.push_back({{"stage", name}, {"run_id", nullptr}, {"action", f.get()}});
  }
  Json entry = {{"source", source}, {"stages", actions}};
  {
    const auto now = std::chrono::system_clock::now();
    const std::time_t tt = std::chrono::system_clock::to_time_t(now);
    std::tm tm{};
    gmtime_r(&tt, &tm);
    char buf[32];
    std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
    entry["at"] = buf;
  }
  if (registry_) registry_->record_estop(entry);
  return entry;
}

}  // namespace pealab::runs

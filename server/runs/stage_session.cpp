#include "runs/stage_session.hpp"

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <limits>
#include <spdlog/spdlog.h>
#include <time.h>

#include "control/controller.hpp"
#include "realtime/monotonic_clock.hpp"
#include "realtime/realtime_loop.hpp"

namespace pealab::runs {

using Json = nlohmann::json;
using realtime::monotonic_ns;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr std::int64_t kDutiesNs = 50'000'000;  // mailbox, live timing, link state: 20 times a second
constexpr double kConfirmTimeoutS = 0.2;        // one hold_safe attempt

void sleep_until_ns(std::int64_t t) noexcept {
  timespec ts{static_cast<time_t>(t / 1'000'000'000), static_cast<long>(t % 1'000'000'000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
  }
}

std::string ms_text(std::int64_t ns) {
  const double ms = static_cast<double>(ns) / 1e6;
  char buf[32];
  std::snprintf(buf, sizeof buf, ms >= 10 ? "%.0f" : "%.1f", ms);
  return buf;
}

// The Experiment owns its backend; the session owns the HardwareStage (its supervisor watches
// it even while the Experiment is being built or torn down), so the Experiment gets this view.
class BorrowedBackend final : public Backend {
 public:
  explicit BorrowedBackend(stages::HardwareStage& hw) : hw_(hw) {}
  void reset(std::uint64_t seed, double u_hold) override { hw_.reset(seed, u_hold); }
  double read() noexcept override { return hw_.read(); }
  double write(double u_cmd) noexcept override { return hw_.write(u_cmd); }
  void advance(double dt, double d_um) noexcept override { hw_.advance(dt, d_um); }
  double true_position() const noexcept override { return hw_.true_position(); }
  bool healthy() const noexcept override { return hw_.healthy(); }
  double dac(double u_cmd) const noexcept override { return hw_.dac(u_cmd); }
  const char* fault_reason() const noexcept override { return hw_.fault_reason(); }

 private:
  stages::HardwareStage& hw_;
};

Json percentiles_json(const realtime::Percentiles& p) { return {{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}}; }

}  // namespace

// The single-slot mailbox of live parameter changes: the supervisor fills it (state 0 -> 1), the
// loop applies it between two samples (1 -> 2), the supervisor reports and empties it (2 -> 0).
struct StageSession::Mailbox {
  static constexpr std::size_t kMax = 64;
  std::atomic<int> state{0};
  std::size_t n = 0;
  std::array<std::size_t, kMax> index{};
  std::array<double, kMax> value{}, old{};
  std::array<bool, kMax> ok{};
  double t = 0.0;
  std::optional<PendingChange> current;  // supervisor only
};

std::int64_t StageSession::loop_limit_ns(double dt) noexcept {
  return std::max<std::int64_t>(static_cast<std::int64_t>(std::llround(10.0 * dt * 1e9)), 5'000'000);
}

StageSession::StageSession(StageRunner& runner, std::shared_ptr<LiveRun> run, const stages::StageConfig& stage,
                           stages::StageIo* link, std::string open_error)
    : runner_(runner),
      writer_(runner.writer_),
      run_(std::move(run)),
      stage_(stage),
      link_(link),
      open_error_(std::move(open_error)),
      setup_reason_("controller did not return within " + ms_text(kSetupLimitNs) + " ms (create or reset)"),
      loop_reason_("controller did not return within " + ms_text(loop_limit_ns(run_->dt())) + " ms (" +
                   std::to_string(static_cast<std::int64_t>(std::llround(static_cast<double>(loop_limit_ns(run_->dt())) /
                                                                          (run_->dt() * 1e9)))) +
                   " periods)"),
      box_(std::make_unique<Mailbox>()) {}

StageSession::~StageSession() {
  if (supervisor_.joinable()) supervisor_.join();
}

void StageSession::wait_supervisor(std::int64_t deadline_ns) const {
  if (finalizer_.load(std::memory_order_acquire) != kSupervisor) return;
  while (!supervisor_done_.load(std::memory_order_acquire) && monotonic_ns() < deadline_ns)
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
}

void StageSession::release() {
  if (auto* reg = runner_.registry()) reg->set_held(stage_.name, "");
  runner_.finished(run_);
}

void StageSession::run() {
  LiveRun& run = *run_;
  const ExperimentConfig& cfg = run.config();
  auto* registry = runner_.registry();
  auto log = spdlog::get("pealab");

  if (!link_) {
    registry->set_link(stage_.name, "lost", false);
    writer_.finish_without_result(run, "failed", "stage '" + stage_.name + "': " + open_error_);
    return release();
  }
  if (run.estop_requested()) {  // the e-stop came between the 201 and this thread
    writer_.record_event(run, std::nullopt, "warning", {{"message", "faulted: emergency stop before the run began"}});
    writer_.finish_without_result(run, "faulted", "emergency stop");
    return release();
  }

  // Everything slow before the begin packet: the loop's histograms, the supervisor's thread.
  realtime::RealtimeOptions ro;
  ro.dt_s = cfg.dt;
  ro.lock_memory = runner_.setup_.lock_memory;
  ro.fifo_priority = runner_.setup_.priority;
  ro.cpu = runner_.setup_.cpu;
  ro.max_consecutive_overruns = cfg.realtime.max_consecutive_overruns;
  try {
    loop_ = std::make_unique<realtime::RealtimeLoop>(ro);
  } catch (const std::exception& e) {
    writer_.finish_without_result(run, "failed", std::string("stage '") + stage_.name + "': " + e.what());
    return release();
  }
  hw_ = std::make_unique<stages::HardwareStage>(*link_, stage_.safety, cfg.dt);
  hw_->defer_begin();  // sent last in the set-up, right before the first period
  supervisor_ = std::thread([this] { supervise(); });

  // Set-up, on the loop's thread once its memory is locked and its priority taken, right before
  // the first period: build the run (the controller's create and reset are watched) and begin the
  // far side, whose watchdog then counts; nothing slow comes between the begin and the first
  // command.
  Experiment* expp = nullptr;
  std::string setup_error;
  const auto prepare = [&] {
    hw_->enter_controller();
    try {
      run.attach(std::make_unique<Experiment>(cfg, std::make_unique<BorrowedBackend>(*hw_)));
    } catch (const std::exception& e) {
      setup_error = e.what();
    } catch (...) {
      setup_error = "an exception that is not a std::exception";
    }
    hw_->leave_controller();
    if (!setup_error.empty() || finalizer_.load(std::memory_order_acquire) == kSupervisor) return;
    expp = run.experiment();
    registry->set_link(stage_.name, "up", true);
    run.set_running(params_json(expp->controller()));
    bool started = false;
    try {
      started = writer_.store().start_run(run.id());
    } catch (const std::exception&) {
    }
    if (!started) expp->fault("the run was no longer queued");
    // After attach (release): the supervisor reads the experiment from now on.
    phase_.store(hw_->pre_roll_left() > 0 ? Phase::kPreRoll : Phase::kRun, std::memory_order_release);
    try {
      hw_->begin_now();  // the far side's watchdog counts from here: the first period follows
    } catch (const std::exception& e) {
      setup_error = e.what();  // no run on the far side: a set-up failure, stored `failed` below
      expp = nullptr;
    }
  };

  const std::int64_t dt_ns = static_cast<std::int64_t>(std::llround(cfg.dt * 1e9));
  // The measurement of a sample is waited for until shortly before the period ends, leaving time
  // for the controller and the command (a fifth of the period, at least 20 us). A sample that
  // starts late (this thread was preempted; the loop catches up) still gets the same window from
  // its actual start: a link loss is the far side not answering, never our own lateness.
  const std::int64_t margin_ns = std::max<std::int64_t>(dt_ns / 5, 20'000);
  std::int64_t window_ns = std::max<std::int64_t>(dt_ns - margin_ns, 20'000);
  // A longer reply timeout (the admin's) trades overruns for lost samples: each sample waits.
  if (const double w = link_->min_read_window_s(); w > 0)
    window_ns = std::max(window_ns, static_cast<std::int64_t>(std::llround(w * 1e9)));
  stages::HardwareStage& hw = *hw_;
  Mailbox& box = *box_;

  // The loop body: pre-roll, then the same advance(1) as the simulator between the mailbox and
  // the flags, then the post-roll. No allocation, lock or log in here.
  const realtime::RealtimeLoop::Body body = [&](std::int64_t, std::int64_t deadline, std::int64_t& rtt) {
    if (!expp) return realtime::Tick::kDone;  // set-up failed, or the supervisor took it
    Experiment& exp = *expp;
    const std::int64_t t0 = monotonic_ns();
    hw.set_deadline(std::max(deadline - margin_ns, t0 + window_ns));
    const Phase phase = phase_.load(std::memory_order_relaxed);
    if (phase == Phase::kPostRoll) {
      const bool done = hw.ramp_step();
      rtt = hw.last_round_trip_ns();
      return done ? realtime::Tick::kDone : realtime::Tick::kContinue;
    }
    if (run.estop_requested()) hw.request_fault("emergency stop");
    if (run.estop_requested() || run.stop_requested()) seen_request_.store(true, std::memory_order_release);
    if (phase == Phase::kPreRoll) {
      if (run.stop_requested()) exp.stop();
      if (exp.status() == RunStatus::kRunning && hw.pre_roll_step()) {
        if (const char* why = hw.fault_reason()) exp.fault(why);
        else phase_.store(Phase::kRun, std::memory_order_relaxed);
      }
      rtt = hw.last_round_trip_ns();
    } else {
      if (box.state.load(std::memory_order_acquire) == 1) {
        auto& c = exp.controller();
        hw.enter_controller();  // a plugin's set_params is the controller's too
        for (std::size_t i = 0; i < box.n; ++i) {
          box.old[i] = c.params()[box.index[i]];
          box.ok[i] = c.set_param(box.index[i], box.value[i]);
        }
        hw.leave_controller();
        box.t = exp.time();
        box.state.store(2, std::memory_order_release);
      }
      if (run.stop_requested()) exp.stop();
      if (exp.status() == RunStatus::kRunning) {
        exp.advance(1);
        hw.leave_controller();  // a diverging controller ends the sample before its write
        run.publish(exp.steps_done());
        rtt = hw.last_round_trip_ns();
      }
    }
    if (exp.status() != RunStatus::kRunning) {
      phase_.store(Phase::kPostRoll, std::memory_order_relaxed);  // from the next sample on, on this loop
      hw.ramp_to_safe();
    }
    return realtime::Tick::kContinue;
  };

  std::vector<std::string> notes;
  const std::atomic<bool> never{false};
  bool loop_failed = false;
  std::string loop_error;
  try {
    const realtime::LoopEnd end = loop_->run(body, never, prepare);
    if (!expp) throw std::runtime_error("");  // set-up failed: handled below, not as a loop failure
    Experiment& exp = *expp;
    for (const auto& n : loop_->report().setup_notes) notes.push_back(n);
    if (end == realtime::LoopEnd::kOverruns) {
      // The overrun policy ended the loop: fault the run, then ramp on a fresh loop of the same setup.
      exp.fault("too many consecutive overruns (realtime.max_consecutive_overruns)");
      notes.push_back("the loop stopped after " + std::to_string(ro.max_consecutive_overruns) +
                      " consecutive overruns; the ramp to safe_u ran on a new loop");
      if (phase_.load() != Phase::kPostRoll) {
        phase_.store(Phase::kPostRoll);
        hw.ramp_to_safe();
      }
      ro.max_consecutive_overruns = 0;
      realtime::RealtimeLoop ramp_loop(ro);
      ramp_loop.run(body, never);
    }
  } catch (const std::exception& e) {
    loop_failed = expp != nullptr;
    loop_error = e.what();
  }
  if (!expp) {  // the set-up failed (or never came back): no run to drive
    int mine = kNobody;
    const bool ours = finalizer_.compare_exchange_strong(mine, kStageThread);
    loop_done_.store(true, std::memory_order_release);
    supervisor_.join();
    if (!ours) return;  // the supervisor took it (a create or reset that came back too late)
    if (setup_error.empty()) setup_error = loop_error.empty() ? "the set-up did not finish" : loop_error;
    std::lock_guard gate(runner_.slot(stage_.name).gate);  // the link, with the e-stop and resets
    registry->set_link(stage_.name, "lost", false);
    // A begin may have gone out before the controller's reset threw: take the output safe again.
    confirm_safe(false);
    writer_.finish_without_result(run, "failed", "stage '" + stage_.name + "': " + setup_error);
    return release();
  }
  Experiment& exp = *expp;
  if (loop_failed) {
    // The loop could not run: fault and ramp from this thread, paced by sleeps.
    exp.fault("the real-time loop failed");
    notes.push_back("the real-time loop failed: " + loop_error + "; ramped to safe_u from the run thread");
    if (phase_.load() != Phase::kPostRoll) {
      phase_.store(Phase::kPostRoll);
      hw.ramp_to_safe();
    }
    std::int64_t next = monotonic_ns();
    for (bool done = false; !done;) {
      next += dt_ns;
      hw.set_deadline(next - margin_ns);
      done = hw.ramp_step();
      sleep_until_ns(next);
    }
  }

  int mine = kNobody;
  if (!finalizer_.compare_exchange_strong(mine, kStageThread)) {
    // The supervisor took over while this thread was away (a controller that came back late):
    // it stored the run and holds the stage until the far side confirms; nothing more here.
    loop_done_.store(true, std::memory_order_release);
    supervisor_.join();
    return;
  }
  loop_done_.store(true, std::memory_order_release);
  supervisor_.join();
  std::lock_guard gate(runner_.slot(stage_.name).gate);  // the link, with the e-stop and resets
  confirm_safe(false);
  const char* why = hw.fault_reason();
  registry->set_link(stage_.name, why && std::string(why).rfind("link lost", 0) == 0 ? "lost" : "idle", false);
  for (const auto& n : notes)
    if (log) log->warn("stage run={} stage={} realtime: {}", run.id(), stage_.name, n);
  store(exp, notes, loop_.get());
  release();
}

bool StageSession::confirm_safe(bool keep_trying) {
  if (!link_) return false;
  for (int attempt = 0;; ++attempt) {
    if (auto a = link_->hold_safe(stage_.safety.safe_u, kConfirmTimeoutS)) {
      // The far side answered: it applies the safe code (within one code) unless it cannot say.
      if (a->applied_code < 0 || a->commanded_code < 0 || std::llabs(a->applied_code - a->commanded_code) <= 1) {
        safe_confirmed_.store(true, std::memory_order_release);
        return true;
      }
    }
    if (!keep_trying || (shutting_down_.load(std::memory_order_acquire) && attempt >= 2)) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
}

Json StageSession::timing_json(const realtime::RealtimeLoop* loop, const std::vector<std::string>& extra_notes) const {
  const stages::IoCounters io = link_->counters();
  Json notes = Json::array();
  for (const auto& n : extra_notes) notes.push_back(n);
  Json j = {{"lost", io.lost},
            {"late", io.late},
            {"sent", io.sent},
            {"received", io.received},
            {"run_samples", run_->published()},
            {"period_us", run_->dt() * 1e6},
            {"clamped", hw_->clamped()},
            {"slewed", hw_->slewed()},
            {"pre_roll", static_cast<std::int64_t>(hw_->roll().pre_u.size())},
            {"post_roll", static_cast<std::int64_t>(hw_->roll().post_u.size())},
            {"safe_confirmed", safe_confirmed_.load()},
            {"setup_notes", notes}};
  if (loop) {
    j["wake_latency_us"] = percentiles_json(loop->wake_latency().percentiles());
    j["exec_us"] = percentiles_json(loop->exec_time().percentiles());
    j["round_trip_us"] = percentiles_json(loop->round_trip().percentiles());
    j["overruns"] = loop->overruns();
    j["samples"] = loop->samples_done();
    j["histogram"] = {{"bin_us", realtime::RealtimeLoop::kReportBinUs},
                      {"counts", loop->wake_latency().coarse(realtime::RealtimeLoop::kReportBinUs,
                                                            realtime::RealtimeLoop::kReportBins)}};
  }
  j["ramp"] = {{"safe_u", stage_.safety.safe_u}, {"ramp_time", stage_.safety.ramp_time}, {"u_final", hw_->last_output()}};
  return j;
}

void StageSession::store(Experiment& exp, const std::vector<std::string>& notes, const realtime::RealtimeLoop* loop) {
  LiveRun& run = *run_;
  const RunStatus st = exp.status();
  RunOutcome out;
  out.status = to_string(st);
  if (st == RunStatus::kFaulted || st == RunStatus::kDiverged) {
    out.error = exp.divergence_reason();
    // A diverging controller on hardware is a fault too: the stage was taken to safe_u.
    out.status = "faulted";
  } else if (st == RunStatus::kStopped) {
    out.error = run.stop_reason();
  }
  if (const char* fault = exp.controller().fault()) {  // a plugin threw: the run failed, with its message
    out.status = "failed";
    out.error = std::string(fault);
  }
  if (st == RunStatus::kStopped) writer_.record_event(run, exp.time(), "stop", {{"reason", *out.error}});
  if (out.status == "faulted") writer_.record_event(run, exp.time(), "warning", {{"message", "faulted: " + *out.error}});
  out.timing = timing_json(loop, notes);

  // The stored trace: the pre-roll rows, the run's, the post-roll rows; `roll` says which.
  const auto& tr = exp.trace();
  const auto& roll = hw_->roll();
  const std::size_t pre = roll.pre_u.size(), post = roll.post_u.size(), n = tr.size();
  std::vector<std::vector<double>> cols(tr.channels().size() + 1);
  const double dt = run.dt();
  const double t_first = -static_cast<double>(run.config().settle_steps()) * dt;
  const double t_last = n ? tr.channel(0)[n - 1] : t_first - dt;
  for (std::size_t c = 0; c < tr.channels().size(); ++c) {
    const std::string& name = tr.channels()[c];
    auto& col = cols[c];
    col.reserve(pre + n + post);
    for (std::size_t i = 0; i < pre; ++i) {
      if (name == "t") col.push_back(t_first - static_cast<double>(pre - i) * dt);
      else if (name == "x") col.push_back(roll.pre_x[i]);
      else if (name == "u") col.push_back(roll.pre_u[i]);
      else if (name == "d") col.push_back(0.0);
      else col.push_back(kNaN);
    }
    const auto run_rows = tr.channel(c);
    col.insert(col.end(), run_rows.begin(), run_rows.end());
    for (std::size_t i = 0; i < post; ++i) {
      if (name == "t") col.push_back(t_last + static_cast<double>(i + 1) * dt);
      else if (name == "x") col.push_back(i < roll.post_x.size() ? roll.post_x[i] : kNaN);
      else if (name == "u") col.push_back(roll.post_u[i]);
      else if (name == "d") col.push_back(0.0);
      else col.push_back(kNaN);
    }
  }
  auto& flag = cols.back();
  flag.assign(pre, -1.0);
  flag.resize(pre + n, 0.0);
  flag.resize(pre + n + post, 1.0);
  out.channel_names = tr.channels();
  out.channel_names.push_back("roll");
  for (const auto& c : cols) out.channels.emplace_back(c);
  writer_.store_result(run, exp, std::move(out));
}

void StageSession::supervise() {
  const std::int64_t loop_limit = loop_limit_ns(run_->dt());
  const auto poll = std::chrono::nanoseconds(std::clamp<std::int64_t>(loop_limit / 10, 200'000, 1'000'000));
  std::int64_t next_duties = monotonic_ns();
  std::int64_t last_contact = -1;
  int tick = 0;
  while (!loop_done_.load(std::memory_order_acquire)) {
    std::this_thread::sleep_for(poll);
    const std::int64_t now = monotonic_ns();
    const std::int64_t since = hw_->controller_since_ns();
    const std::int64_t limit = phase_.load(std::memory_order_acquire) == Phase::kSetup ? kSetupLimitNs : loop_limit;
    if (since > 0 && now - since > limit && !loop_done_.load(std::memory_order_acquire)) {
      int expected = kNobody;
      if (finalizer_.compare_exchange_strong(expected, kSupervisor)) {
        take_over();
        supervisor_done_.store(true, std::memory_order_release);
        return;
      }
    }
    if (seen_request_.load(std::memory_order_acquire)) run_->acknowledge();
    if (now >= next_duties) {
      next_duties = now + kDutiesNs;
      duties(last_contact, ++tick);
    }
  }
  if (box_->current)  // the loop ended before it took the change
    writer_.answer(std::move(box_->current->done),
                   refused(ParamResult::Outcome::kNotRunning, "the run ended before the change was applied"));
}

void StageSession::duties(std::int64_t& last_contact, int tick) {
  LiveRun& run = *run_;
  Mailbox& box = *box_;
  // The experiment exists (and is attached) once the set-up phase is over (release/acquire).
  Experiment* exp = phase_.load(std::memory_order_acquire) == Phase::kSetup ? nullptr : run.experiment();
  if (exp && box.state.load(std::memory_order_acquire) == 2) {
    const auto schema = exp->controller().schema();
    Json applied = Json::object();
    for (std::size_t i = 0; i < box.n; ++i) {
      if (!box.ok[i]) continue;
      const std::string name(schema[box.index[i]].name);
      applied[name] = box.value[i];
      writer_.record_event(run, box.t, "param", {{"name", name}, {"value", box.value[i]}, {"old", box.old[i]}});
    }
    run.merge_params(applied);
    ParamResult res;
    res.applied = applied;
    res.t = box.t;
    writer_.answer(std::move(box.current->done), std::move(res));
    box.current.reset();
    box.state.store(0, std::memory_order_release);
  }
  if (exp && !box.current && box.state.load(std::memory_order_acquire) == 0 &&
      phase_.load(std::memory_order_acquire) == Phase::kRun) {
    if (auto change = run.pop_pending()) {
      box.n = std::min(change->values.size(), Mailbox::kMax);
      for (std::size_t i = 0; i < box.n; ++i) {
        box.index[i] = change->values[i].first;
        box.value[i] = change->values[i].second;
      }
      box.current = std::move(change);
      box.state.store(1, std::memory_order_release);
    }
  }
  if (tick % 5 == 0 && loop_) {  // ~4 times a second
    Json live = {{"live", true},
                 {"wake_latency_us", percentiles_json(loop_->wake_latency().percentiles())},
                 {"exec_us", percentiles_json(loop_->exec_time().percentiles())},
                 {"round_trip_us", percentiles_json(loop_->round_trip().percentiles())},
                 {"overruns", loop_->overruns()},
                 {"lost", hw_->lost()},
                 {"samples", loop_->samples_done()},
                 {"period_us", run.dt() * 1e6},
                 {"clamped", hw_->clamped()},
                 {"slewed", hw_->slewed()},
                 {"histogram", {{"bin_us", realtime::RealtimeLoop::kReportBinUs},
                                {"counts", loop_->wake_latency().coarse(realtime::RealtimeLoop::kReportBinUs,
                                                                       realtime::RealtimeLoop::kReportBins)}}}};
    run.set_live_timing(std::move(live));
    const std::int64_t contact = hw_->last_contact_sample();
    if (auto* reg = runner_.registry())
      reg->set_link(stage_.name, hw_->fault_reason() && contact == last_contact ? "lost" : "up", contact != last_contact);
    last_contact = contact;
  }
}

void StageSession::take_over() {
  LiveRun& run = *run_;
  const bool in_setup = phase_.load(std::memory_order_acquire) == Phase::kSetup;
  const std::string& why = in_setup ? setup_reason_ : loop_reason_;
  auto* registry = runner_.registry();
  auto log = spdlog::get("pealab");
  // Fault the stage and take its link: a loop that comes back sends nothing more.
  const bool clean = hw_->take_over(why.c_str(), 2'000'000);
  if (log) log->error("stage run={} stage={} {}: the supervisor takes the stage to safe_u", run.id(), stage_.name, why);
  if (registry)
    registry->set_held(stage_.name, "run " + std::to_string(run.id()) + ": " + why +
                                        "; held until the far side confirms safe_u");
  // The post-roll from this thread, paced at dt, never faster than the loop's own ramp.
  const auto& L = stage_.safety;
  const double dt = run.dt();
  const double from = hw_->last_output();
  const auto steps = std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(L.ramp_time / dt - 1e-9)));
  std::int64_t k = hw_->sample_index();
  std::int64_t next = monotonic_ns();
  const auto dt_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  for (std::int64_t i = 1; i <= steps; ++i) {
    const double u = i == steps ? L.safe_u : from + (L.safe_u - from) * static_cast<double>(i) / static_cast<double>(steps);
    const double q = link_->dac_within(std::clamp(u, L.u_min, L.u_max), L.u_min, L.u_max);
    link_->write(k++, std::isfinite(q) ? q : L.safe_u);
    next += dt_ns;
    sleep_until_ns(next);
  }
  // The run as far as it got: faulted, from a copy of its published rows (the loop's thread is
  // still inside the controller and may never return).
  if (!in_setup && run.experiment()) {
    writer_.record_event(run, std::nullopt, "warning", {{"message", "faulted: " + why}});
    const auto rows = static_cast<std::size_t>(run.published());
    std::vector<std::vector<double>> cols;
    for (const double* c : run.columns()) cols.emplace_back(c, c + rows);
    RunOutcome out;
    out.status = "faulted";
    out.error = why;
    const stages::IoCounters io = link_->counters();
    out.timing = {{"lost", io.lost},
                  {"sent", io.sent},
                  {"received", io.received},
                  {"run_samples", run.published()},
                  {"period_us", dt * 1e6},
                  {"supervisor", {{"took_over", true}, {"loop_released_link", clean}, {"ramp_samples", steps}}},
                  {"ramp", {{"safe_u", L.safe_u}, {"ramp_time", L.ramp_time}, {"u_final", L.safe_u}}}};
    if (loop_) {
      out.timing["wake_latency_us"] = percentiles_json(loop_->wake_latency().percentiles());
      out.timing["exec_us"] = percentiles_json(loop_->exec_time().percentiles());
      out.timing["overruns"] = loop_->overruns();
      out.timing["samples"] = loop_->samples_done();
    }
    writer_.store_snapshot(run, run.channel_names(), std::move(cols), std::move(out));
  } else {
    writer_.finish_without_result(run, "faulted", why);
  }
  if (registry) registry->set_link(stage_.name, "idle", false);
  // Held until the far side confirms safe_u (retried; at shutdown, a few more tries).
  if (confirm_safe(true)) {
    if (log) log->warn("stage run={} stage={} the far side confirmed safe_u after the take-over", run.id(), stage_.name);
    release();
  }
}

}  // namespace pealab::runs

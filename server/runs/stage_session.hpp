#pragma once
// StageSession: one run on a hardware stage, on its own thread (StageRunner starts it):
//   set-up (the Experiment over a HardwareStage on the stage's link; begin at the hold voltage,
//   after a pre-roll from safe_u when the jump exceeds one slew step), then a RealtimeLoop
//   periodic at dt calling the same Experiment::advance(1) per sample as the simulator, then the
//   post-roll to safe_u on the same loop, the far side's confirmation of safe_u, and the stored
//   result (the pre- and post-roll rows around the run's, flagged in the `roll` channel).
//
// Only the loop's thread touches the Experiment while it runs. What reaches it from other
// threads goes through atomics: stop and e-stop flags, and a single-slot parameter mailbox. The
// loop body never allocates, locks, logs, or calls the database or JSON.
//
// Beside the loop runs a supervisor thread. It fills the mailbox, publishes live timing and link
// state, and watches the controller: when a call into it (create, reset, step, set_params) has
// not returned within max(10 periods, 5 ms) in the loop (2 s at set-up) it faults the run
// ("controller did not return within N ms"), takes the link from the loop, ramps the output to
// safe_u from its own thread, stores the run, and keeps the stage held until the far side has
// confirmed safe_u. The loop's thread may never come back; nothing waits for it.
#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <thread>

#include "runs/live_run.hpp"
#include "runs/run_writer.hpp"
#include "runs/stage_runner.hpp"
#include "stages/hardware_stage.hpp"

namespace pealab::realtime {
class RealtimeLoop;
}

namespace pealab::runs {

class StageSession {
 public:
  /// `link` is the stage's opened StageIo, or null with `open_error` saying why it could not open.
  StageSession(StageRunner& runner, std::shared_ptr<LiveRun> run, const stages::StageConfig& stage,
               stages::StageIo* link, std::string open_error);
  ~StageSession();  ///< joins the supervisor (it has ended by then)
  StageSession(const StageSession&) = delete;
  StageSession& operator=(const StageSession&) = delete;

  /// The stage thread: the whole run, stored at the end (unless the supervisor stored it).
  void run();
  /// SIGTERM: the supervisor stops retrying a confirmation that does not come.
  void shutting_down() noexcept { shutting_down_.store(true, std::memory_order_release); }
  /// Waits (until `deadline_ns`, CLOCK_MONOTONIC) for a supervisor that took over to finish.
  void wait_supervisor(std::int64_t deadline_ns) const;

  /// The hang limits: in the loop max(10 dt, 5 ms), at set-up 2 s.
  static std::int64_t loop_limit_ns(double dt) noexcept;
  static constexpr std::int64_t kSetupLimitNs = 2'000'000'000;

 private:
  struct Mailbox;
  enum class Phase { kSetup, kPreRoll, kRun, kPostRoll };
  enum : int { kNobody = 0, kStageThread = 1, kSupervisor = 2 };

  void supervise();
  void duties(std::int64_t& last_contact, int tick);
  void take_over();
  bool confirm_safe(bool keep_trying);
  void store(Experiment& exp, const std::vector<std::string>& notes, const realtime::RealtimeLoop* loop);
  nlohmann::json timing_json(const realtime::RealtimeLoop* loop, const std::vector<std::string>& notes) const;
  void release();

  StageRunner& runner_;
  RunWriter& writer_;
  std::shared_ptr<LiveRun> run_;
  const stages::StageConfig& stage_;
  stages::StageIo* link_;
  const std::string open_error_;
  const std::string setup_reason_, loop_reason_;  // the hang reasons, built before anything runs
  std::unique_ptr<stages::HardwareStage> hw_;
  std::unique_ptr<Mailbox> box_;
  std::unique_ptr<realtime::RealtimeLoop> loop_;
  std::atomic<Phase> phase_{Phase::kSetup};
  std::atomic<int> finalizer_{kNobody};       // who stores the run: the stage thread or the supervisor
  std::atomic<bool> loop_done_{false};        // the stage thread is past the loop
  std::atomic<bool> seen_request_{false};     // the loop acted on a stop or e-stop
  std::atomic<bool> shutting_down_{false};
  std::atomic<bool> supervisor_done_{false};  // after a take-over: the supervisor has finished
  std::atomic<bool> safe_confirmed_{false};
  std::thread supervisor_;
};

}  // namespace pealab::runs

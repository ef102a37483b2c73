// pealab bench realtime: the timing figures of a hardware run without hardware: RealtimeLoop +
// UdpStageIo + a controller step against `pealab plantd --mode free` (tests/server/bench/
// realtime_bench.sh runs it idle and with the other core busy, beside cyclictest).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "control/controller.hpp"
#include "stages/backends/udp/udp_stage_io.hpp"
#include "plant/pea_stage.hpp"
#include "presets/presets.hpp"
#include "realtime/realtime_loop.hpp"
#include "signal/reference.hpp"

namespace pealab::cli {

namespace {

struct Options {
  std::string address;
  double seconds = 60.0;
  double rate = 5000.0;
  std::string controller = "pid_dob";
  int fifo = 80;
  int cpu = -1;
  bool no_mlock = false;
  std::string label = "run";
};

nlohmann::json to_json(const realtime::Percentiles& p) { return {{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}}; }

int run(const Options& o) {
  const double dt = 1.0 / o.rate;
  const auto n = static_cast<std::int64_t>(o.seconds * o.rate);
  const ControllerInfo* info = find_controller(o.controller);
  if (!info) {
    std::cerr << "pealab bench realtime: --controller: unknown type '" << o.controller << "'\n";
    return kExitBadInput;
  }
  const auto tuned = presets::tuned_params(o.controller);
  auto controller = info->create(tuned ? *tuned : default_params(*info));
  const Reference ref(ReferenceConfig{});  // 2 um sine at 1 Hz around 5 um
  const auto p = PeaStage::default_params();

  stages::udp::UdpSettings settings;
  settings.address = o.address;
  std::unique_ptr<stages::udp::UdpStageIo> io;
  try {
    io = std::make_unique<stages::udp::UdpStageIo>(settings, stages::Calibration{});
    io->open();
    const double u_hold = io->dac(ref.at(0.0).xd * p[PeaStage::kK] / p[PeaStage::kA]);
    io->begin(1, u_hold, dt);
    controller->reset(dt, u_hold);
  } catch (const std::invalid_argument& e) {
    std::cerr << "pealab bench realtime: --address: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "pealab bench realtime: " << e.what() << "\n";
    return 1;
  }

  realtime::RealtimeOptions ro;
  ro.dt_s = dt;
  ro.lock_memory = !o.no_mlock;
  ro.fifo_priority = o.fifo;
  ro.cpu = o.cpu;
  realtime::RealtimeLoop loop(ro);
  std::atomic<bool> stop{false};
  double y_last = ref.at(0.0).xd;
  double u_last = 0.0;  // the last command applied
  Controller& ctl = *controller;
  stages::udp::UdpStageIo& link = *io;
  // The reply is waited for as a stage run waits for it: until a fifth of the period (at least
  // 20 us) before the deadline, and a sample that starts late (this thread was held up) gets the
  // same window from its actual start, so a reply counts lost only when the far side was late.
  const auto dt_ns = static_cast<std::int64_t>(std::llround(dt * 1e9));
  const std::int64_t margin_ns = std::max<std::int64_t>(dt_ns / 5, 20'000);
  const std::int64_t window_ns = std::max<std::int64_t>(dt_ns - margin_ns, 20'000);
  // One sample: measure (the reply to the previous command), control, command.
  const auto end = loop.run(
      [&](std::int64_t k, std::int64_t deadline, std::int64_t& round_trip) {
        const auto s = link.read(k, std::max(deadline - margin_ns, hil::monotonic_ns() + window_ns));
        if (s.ok) y_last = s.x_um;
        round_trip = s.round_trip_ns;
        const double t = static_cast<double>(k) * dt;
        u_last = link.write(k, ctl.step({t, y_last}, ref.at(t)));
        return k + 1 >= n ? realtime::Tick::kDone : realtime::Tick::kContinue;
      },
      stop);
  // A safe message holding the last command disarms plantd's watchdog; then the socket closes.
  (void)link.hold_safe(u_last, 0.2);
  link.close();

  const auto r = loop.report();
  const auto c = link.counters();
  for (const auto& note : r.setup_notes) std::cerr << "note: " << note << "\n";
  std::printf("%s: %lld samples at %.0f Hz through %s (%s), end %s\n", o.label.c_str(), static_cast<long long>(r.samples),
              o.rate, o.address.c_str(), o.controller.c_str(),
              end == realtime::LoopEnd::kDone ? "done" : (end == realtime::LoopEnd::kOverruns ? "overruns" : "stopped"));
  std::printf("  wake-up latency us: p50 %.1f  p99 %.1f  max %.1f\n", r.wake_latency_us.p50, r.wake_latency_us.p99,
              r.wake_latency_us.max);
  std::printf("  exec time us:       p50 %.1f  p99 %.1f  max %.1f\n", r.exec_us.p50, r.exec_us.p99, r.exec_us.max);
  std::printf("  round trip us:      p50 %.1f  p99 %.1f  max %.1f\n", r.round_trip_us.p50, r.round_trip_us.p99,
              r.round_trip_us.max);
  std::printf("  overruns %lld, lost %lld, late %lld\n", static_cast<long long>(r.overruns), static_cast<long long>(c.lost),
              static_cast<long long>(c.late));
  nlohmann::json j{{"label", o.label},
                   {"samples", r.samples},
                   {"rate_hz", o.rate},
                   {"wake_latency_us", to_json(r.wake_latency_us)},
                   {"exec_us", to_json(r.exec_us)},
                   {"round_trip_us", to_json(r.round_trip_us)},
                   {"overruns", r.overruns},
                   {"lost", c.lost},
                   {"late", c.late},
                   {"setup_notes", r.setup_notes}};
  std::printf("JSON %s\n", j.dump().c_str());
  return 0;
}

}  // namespace

void add_bench_realtime_command(CLI::App& bench) {
  auto o = std::make_shared<Options>();
  auto* cmd = bench.add_subcommand("realtime", "Timing figures of the real-time loop through the UDP link (pealab plantd --mode free)");
  cmd->add_option("--address", o->address, "HOST:PORT of pealab plantd (or a stage's far side)")->required();
  cmd->add_option("--seconds", o->seconds, "duration (s)")->check(CLI::Range(0.01, 3600.0));
  cmd->add_option("--rate", o->rate, "sample rate (Hz)")->check(CLI::Range(1.0, 100000.0));
  cmd->add_option("--controller", o->controller, "controller type (its tuned gains)");
  cmd->add_option("--fifo", o->fifo, "SCHED_FIFO priority 1..99 (0: SCHED_OTHER)")->check(CLI::Range(0, 99));
  cmd->add_option("--cpu", o->cpu, "pin the loop to this CPU (-1: no pinning)")->check(CLI::Range(-1, 4095));
  cmd->add_flag("--no-mlock", o->no_mlock, "do not lock memory");
  cmd->add_option("--label", o->label, "name printed with the figures");
  cmd->callback([o] {
    const int rc = run(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli

// pealab plantd: the simulated reference stage (plant-and-paper.md) served over the hardware-in-the-loop protocol
// (server/hil/protocol.hpp), so the `udp` stage backend can be tested without hardware.
#include <pthread.h>
#include <sys/mman.h>

#include <cerrno>
#include <condition_variable>
#include <csignal>
#include <cstring>
#include <mutex>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "cli/commands.hpp"
#include "hil/plant_emulator.hpp"
#include "json/experiment_json.hpp"
#include "realtime/realtime_loop.hpp"

namespace pealab::cli {

namespace {

struct PlantdOptions {
  hil::PlantEmulatorOptions emu;
  std::string mode = "lockstep";
  std::string plant;  // a JSON object {"k": ..., ...} or a file holding one
  int rt_priority = 0;  // SCHED_FIFO priority of the serving thread; 0 = SCHED_OTHER
  int rt_cpu = -1;      // pin the serving thread to this CPU; -1 = no pinning
  bool no_mlock = false;
};

// The plant object is checked by the experiment parser ("backend.plant"), so the ranges and
// messages are the ones a run would give; errors name the field as --plant.NAME.
PeaStage::Params parse_plant(const std::string& arg) {
  std::string text = arg;
  if (!arg.empty() && arg.front() != '{') {
    std::ifstream f(arg);
    if (!f) throw json::ConfigError("--plant", "cannot read file " + arg);
    std::stringstream ss;
    ss << f.rdbuf();
    text = ss.str();
  }
  nlohmann::json plant;
  try {
    plant = nlohmann::json::parse(text, nullptr, true, false);
  } catch (const nlohmann::json::exception& e) {
    throw json::ConfigError("--plant", std::string("not JSON: ") + e.what());
  }
  if (plant.is_object() && plant.contains("backend")) plant = plant["backend"].value("plant", nlohmann::json::object());
  try {
    return json::parse_experiment(nlohmann::json{{"backend", {{"type", "sim"}, {"plant", plant}}}}).backend.plant;
  } catch (const json::ConfigError& e) {
    std::string field = e.field();
    if (field.rfind("backend.plant", 0) == 0) field = "--plant" + field.substr(13);
    const std::string what = e.what();
    throw json::ConfigError(field, what.substr(what.find(": ") == std::string::npos ? 0 : what.find(": ") + 2));
  }
}

int run(PlantdOptions o) {
  sigset_t signals;
  sigemptyset(&signals);
  sigaddset(&signals, SIGINT);
  sigaddset(&signals, SIGTERM);
  pthread_sigmask(SIG_BLOCK, &signals, nullptr);
  try {
    o.emu.mode = o.mode == "free" ? hil::EmulatorMode::kFree : hil::EmulatorMode::kLockstep;
    if (!o.plant.empty()) o.emu.plant = parse_plant(o.plant);
    hil::PlantEmulator emu(o.emu, [](const std::string& line) {
      std::cout << line << std::endl;  // one line, flushed: scripts wait for it
    });
    // Everything slow before the first begin can arrive: memory locked (and so faulted in), the
    // serving thread started, pinned, at its priority, its stack touched; only then the
    // `listening` line that scripts wait for. Each refusal is one line on stderr.
    if (!o.no_mlock && mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
      std::cerr << "pealab plantd: mlockall refused (" << std::strerror(errno) << "): memory not locked" << std::endl;
    std::atomic<bool> stop{false};
    std::mutex m;
    std::condition_variable cv;
    bool ready = false;
    std::vector<std::string> notes;
    std::thread server([&] {
      auto n = realtime::setup_realtime_thread(o.rt_priority, o.rt_cpu);
      {
        std::lock_guard lock(m);
        notes = std::move(n);
        ready = true;
      }
      cv.notify_all();
      emu.serve(stop);
    });
    {
      std::unique_lock lock(m);
      cv.wait(lock, [&] { return ready; });
    }
    for (const auto& n : notes) std::cerr << "pealab plantd: " << n << std::endl;
    std::cout << "plantd: listening on " << emu.address() << " (udp, protocol v1), mode " << o.mode
              << ", watchdog " << o.emu.watchdog_ms << " ms, safe " << o.emu.safe_u << " V, drop " << o.emu.drop
              << ", delay " << o.emu.delay_us << " us" << std::endl;
    int sig = 0;
    sigwait(&signals, &sig);
    stop = true;
    server.join();
    const auto st = emu.stats();
    std::cout << "plantd: stopped (" << (sig == SIGTERM ? "SIGTERM" : "SIGINT") << "): " << st.begins << " begins, "
              << st.commands << " commands, " << st.replies << " replies, " << st.dropped << " dropped, "
              << st.rejected << " rejected, " << st.watchdog_trips << " watchdog trips" << std::endl;
    return 0;
  } catch (const json::ConfigError& e) {
    std::cerr << "pealab plantd: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::invalid_argument& e) {
    std::cerr << "pealab plantd: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "pealab plantd: " << e.what() << "\n";
    return 1;
  }
}

}  // namespace

void add_plantd_command(CLI::App& app) {
  auto o = std::make_shared<PlantdOptions>();
  auto* cmd = app.add_subcommand("plantd", "Serve the simulated reference stage over the hardware-in-the-loop UDP protocol");
  cmd->add_option("--listen", o->emu.listen, "HOST:PORT to listen on (port 0: any free port, printed)")->required();
  cmd->add_option("--mode", o->mode, "lockstep: one sample per command (bit-exact with the simulator); free: own clock at dt, DAC held")
      ->check(CLI::IsMember({"lockstep", "free"}));
  cmd->add_option("--plant", o->plant, "plant parameters: a JSON object {\"k\": ...} or a file holding one (the names of GET /api/plant)");
  cmd->add_option("--noise", o->emu.noise_std_um, "sensor noise standard deviation (um), seeded by each begin")->check(CLI::Range(0.0, 1e3));
  cmd->add_option("--delay-samples", o->emu.delay_samples, "command delay in whole samples (backend.delay_samples)")
      ->check(CLI::Range(0, 1000));
  cmd->add_option("--resonance-hz", o->emu.resonance_hz, "structural mode frequency (backend.resonance.freq_hz; 0: off)")
      ->check(CLI::Range(0.0, 1e5));
  cmd->add_option("--resonance-damping", o->emu.resonance_damping, "structural mode damping ratio (backend.resonance.damping)")
      ->check(CLI::Range(1e-4, 10.0));
  cmd->add_option("--drop", o->emu.drop, "probability that a reply is dropped (fault injection)")->check(CLI::Range(0.0, 1.0));
  cmd->add_option("--delay-us", o->emu.delay_us, "delay every reply by this many microseconds (fault injection)")
      ->check(CLI::Range(std::int64_t{0}, std::int64_t{10'000'000}));
  cmd->add_option("--watchdog-ms", o->emu.watchdog_ms, "no command for this long during a run: output to --safe-u (0: off)")
      ->check(CLI::Range(0, 600'000));
  cmd->add_option("--safe-u", o->emu.safe_u, "V: the watchdog's safe output")->check(CLI::Range(-1e3, 1e3));
  cmd->add_option("--seed", o->emu.seed, "seed of the drop decisions");
  cmd->add_option("--rt-priority", o->rt_priority, "SCHED_FIFO priority of the serving thread (1..99; 0: SCHED_OTHER)")
      ->check(CLI::Range(0, 99));
  cmd->add_option("--rt-cpu", o->rt_cpu, "pin the serving thread to this CPU (-1: no pinning)")->check(CLI::Range(-1, 4095));
  cmd->add_flag("--no-mlock", o->no_mlock, "do not lock memory (mlockall)");
  cmd->callback([o] {
    const int rc = run(*o);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli

#pragma once
// PlantEmulator: the simulated reference stage (core's SimulatedStage) behind the
// hardware-in-the-loop protocol (hil/protocol.hpp), for tests in-process and `pealab plantd`.
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <thread>

#include "plant/pea_stage.hpp"

namespace pealab::hil {

enum class EmulatorMode {
  kLockstep,  ///< each command advances exactly one sample: bit-for-bit the in-process simulation
  kFree,      ///< the plant runs on its own clock at dt with the DAC held, like a real stage
};

struct PlantEmulatorOptions {
  std::string listen = "127.0.0.1:9750";  ///< HOST:PORT to bind; port 0 = an ephemeral port
  EmulatorMode mode = EmulatorMode::kLockstep;
  PeaStage::Params plant = PeaStage::default_params();  ///< DAC/ADC ranges and bits come from here
  double noise_std_um = 0.0;  ///< sensor noise (seeded by each begin's seed), plant-and-paper.md §2
  int delay_samples = 0;      ///< command delay in whole samples (BackendConfig::delay_samples)
  double resonance_hz = 0.0;  ///< structural mode (BackendConfig::resonance); 0 = off
  double resonance_damping = 0.02;
  double drop = 0.0;          ///< probability that a reply is dropped (fault injection)
  std::int64_t delay_us = 0;  ///< every reply is sent this late (fault injection)
  int watchdog_ms = 100;      ///< no command for this long during a run -> output safe; 0 = off
  double safe_u = 0.0;        ///< V: where the watchdog takes the output
  std::uint64_t seed = 1;     ///< seeds the drop decisions
};

/// Counters for tests and the CLI (relaxed atomics, readable from any thread).
struct EmulatorStats {
  std::int64_t begins = 0, commands = 0, safes = 0;
  std::int64_t replies = 0, dropped = 0, rejected = 0;
  std::int64_t watchdog_trips = 0;
  double applied_u = 0.0;  ///< V: the DAC's output now
};

class PlantEmulator {
 public:
  /// Binds options.listen (throws std::runtime_error naming the address on failure; bad
  /// options throw std::invalid_argument naming the option). `on_event` receives one line per
  /// notable event (the watchdog trip), from the serving thread.
  explicit PlantEmulator(PlantEmulatorOptions options, std::function<void(const std::string&)> on_event = {});
  ~PlantEmulator();
  PlantEmulator(const PlantEmulator&) = delete;
  PlantEmulator& operator=(const PlantEmulator&) = delete;

  /// Serves on the calling thread until `stop` is set (checked at least every 20 ms).
  void serve(const std::atomic<bool>& stop);
  /// Serves on a thread of its own until stop() (or destruction).
  void start();
  void stop() noexcept;

  /// The bound port (the ephemeral one when listen's port was 0) and "HOST:PORT".
  std::uint16_t port() const noexcept { return port_; }
  std::string address() const;
  EmulatorStats stats() const noexcept;

 private:
  struct State;
  PlantEmulatorOptions options_;
  std::function<void(const std::string&)> on_event_;
  int fd_ = -1;
  std::uint16_t port_ = 0;
  std::string host_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
  std::unique_ptr<State> state_;
};

}  // namespace pealab::hil

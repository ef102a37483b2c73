#include "hil/plant_emulator.hpp"

#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <deque>
#include <random>
#include <sstream>
#include <stdexcept>

#include "backend/simulated_stage.hpp"
#include "hil/protocol.hpp"
#include "hil/udp_socket.hpp"
#include "plant/quantizer.hpp"

namespace pealab::hil {

namespace {
constexpr std::int64_t kIdleNs = 20'000'000;  // the stop flag is checked at least this often
}

struct PlantEmulator::State {
  explicit State(const PlantEmulatorOptions& o)
      : stage(o.plant, o.noise_std_um, true),
        dac(o.plant[PeaStage::kUMin], o.plant[PeaStage::kUMax], static_cast<int>(o.plant[PeaStage::kDacBits])),
        adc(o.plant[PeaStage::kXMin], o.plant[PeaStage::kXMax], static_cast<int>(o.plant[PeaStage::kAdcBits])),
        drop_rng(o.seed) {
    backend.plant = o.plant;
    backend.noise_std = o.noise_std_um;
    backend.delay_samples = o.delay_samples;
    backend.resonance = {o.resonance_hz, o.resonance_damping};
  }

  SimulatedStage stage;  // the same object the in-process simulation uses: same arithmetic
  BackendConfig backend;  // the stage's options; the mode is discretised for each begin's dt
  Quantizer dac, adc;    // the stage's own converters, for codes <-> values
  std::mt19937_64 drop_rng;
  std::uniform_real_distribution<double> uniform{0.0, 1.0};

  bool running = false;   // a begin arrived: the plant exists (free mode: ticks)
  bool armed = false;     // the watchdog watches (cleared by a trip or a safe message)
  bool tripped = false;   // the watchdog took the output safe; commands ignored until a begin
  bool safe = false;      // a safe message took the output safe
  double dt = 2e-4;
  std::int64_t next_tick_ns = 0;
  std::int64_t last_command_ns = 0;
  double y = 0.0;         // latest measurement (ADC value)
  std::uint32_t dac_code = 0;

  struct Pending {
    std::int64_t due_ns;
    Bytes bytes;
    SocketAddress to;
  };
  std::deque<Pending> pending;  // delayed replies, in due order (the delay is constant)

  std::atomic<std::int64_t> begins{0}, commands{0}, safes{0}, replies{0}, dropped{0}, rejected{0}, trips{0};
  std::atomic<double> applied_u{0.0};

  void apply(std::uint32_t code) {
    const double c = static_cast<double>(code) > dac.max_code() ? dac.max_code() : static_cast<double>(code);
    dac_code = static_cast<std::uint32_t>(c);
    applied_u.store(stage.write(dac.value(c)), std::memory_order_relaxed);
  }
  std::uint32_t adc_code() const { return static_cast<std::uint32_t>(adc.code(y)); }
};

PlantEmulator::PlantEmulator(PlantEmulatorOptions options, std::function<void(const std::string&)> on_event)
    : options_(std::move(options)), on_event_(std::move(on_event)) {
  const auto& o = options_;
  if (!(o.drop >= 0.0 && o.drop <= 1.0)) throw std::invalid_argument("--drop must be in [0, 1]");
  if (o.delay_us < 0 || o.delay_us > 10'000'000) throw std::invalid_argument("--delay-us must be in [0, 10000000]");
  if (o.watchdog_ms < 0 || o.watchdog_ms > 600'000) throw std::invalid_argument("--watchdog-ms must be in [0, 600000]");
  if (!(o.noise_std_um >= 0.0) || !std::isfinite(o.noise_std_um)) throw std::invalid_argument("noise must be >= 0");
  if (o.delay_samples < 0 || o.delay_samples > 1000) throw std::invalid_argument("--delay-samples must be in [0, 1000]");
  if (!(o.resonance_hz >= 0.0 && o.resonance_hz <= 1e5)) throw std::invalid_argument("--resonance-hz must be in [0, 100000]");
  if (!(o.resonance_damping >= 1e-4 && o.resonance_damping <= 10.0))
    throw std::invalid_argument("--resonance-damping must be in [0.0001, 10]");
  if (!std::isfinite(o.safe_u)) throw std::invalid_argument("--safe-u must be finite");
  const SocketAddress a = resolve_address(o.listen, "--listen", true);
  fd_ = ::socket(a.family, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd_ < 0) throw std::runtime_error("plantd: cannot create a socket: " + std::string(std::strerror(errno)));
  if (::bind(fd_, reinterpret_cast<const sockaddr*>(&a.storage), a.length) != 0) {
    const std::string why = std::strerror(errno);
    ::close(fd_);
    throw std::runtime_error("plantd: cannot listen on " + o.listen + ": " + why);
  }
  SocketAddress bound;
  bound.length = sizeof(bound.storage);
  ::getsockname(fd_, reinterpret_cast<sockaddr*>(&bound.storage), &bound.length);
  bound.family = a.family;
  const std::string s = to_string(bound);
  port_ = static_cast<std::uint16_t>(std::stoi(s.substr(s.rfind(':') + 1)));
  host_ = s.substr(0, s.rfind(':'));
  state_ = std::make_unique<State>(options_);
  state_->applied_u = state_->dac(options_.safe_u);
}

PlantEmulator::~PlantEmulator() {
  stop();
  if (fd_ >= 0) ::close(fd_);
}

std::string PlantEmulator::address() const { return host_ + ":" + std::to_string(port_); }

void PlantEmulator::start() {
  if (thread_.joinable()) return;
  stop_ = false;
  thread_ = std::thread([this] { serve(stop_); });
}

void PlantEmulator::stop() noexcept {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

EmulatorStats PlantEmulator::stats() const noexcept {
  const State& s = *state_;
  EmulatorStats r;
  r.begins = s.begins;
  r.commands = s.commands;
  r.safes = s.safes;
  r.replies = s.replies;
  r.dropped = s.dropped;
  r.rejected = s.rejected;
  r.watchdog_trips = s.trips;
  r.applied_u = s.applied_u;
  return r;
}

void PlantEmulator::serve(const std::atomic<bool>& stop) {
  State& s = *state_;
  const bool lockstep = options_.mode == EmulatorMode::kLockstep;
  const std::int64_t delay_ns = options_.delay_us * 1000;
  const std::int64_t watchdog_ns = static_cast<std::int64_t>(options_.watchdog_ms) * 1'000'000;

  auto send_now = [&](const Bytes& b, const SocketAddress& to) {
    (void)::sendto(fd_, b.data(), b.size(), 0, reinterpret_cast<const sockaddr*>(&to.storage), to.length);
  };
  // A reply: dropped with probability `drop`, else sent now or after `delay_us`.
  auto reply = [&](MsgType type, const Packet& in, const SocketAddress& to) {
    Packet m;
    m.type = type;
    m.seq = in.seq;
    m.t_host_ns = in.t_host_ns;
    m.dac_code = s.dac_code;
    m.adc_code = s.adc_code();
    m.status = (s.running ? kBegun : 0u) | (s.tripped ? kWatchdogSafe : 0u) | (s.safe ? kSafe : 0u) |
               (lockstep ? kLockstep : 0u) |
               ((m.adc_code == 0 || static_cast<double>(m.adc_code) >= s.adc.max_code()) ? kAdcOverrange : 0u) |
               (static_cast<double>(in.dac_code) > s.dac.max_code() ? kDacClamped : 0u);
    if (options_.drop > 0.0 && s.uniform(s.drop_rng) < options_.drop) {
      ++s.dropped;
      return;
    }
    ++s.replies;
    if (delay_ns > 0) {
      m.t_far_ns = monotonic_ns() + delay_ns;
      s.pending.push_back({monotonic_ns() + delay_ns, encode(m), to});
    } else {
      m.t_far_ns = monotonic_ns();
      send_now(encode(m), to);
    }
  };

  std::uint8_t buf[kPacketSize + 1];
  while (!stop.load(std::memory_order_relaxed)) {
    // Sleep until the next thing to do: a datagram, a delayed reply, a free-running tick, the
    // watchdog, or the stop check.
    std::int64_t until = monotonic_ns() + kIdleNs;
    if (!s.pending.empty()) until = std::min(until, s.pending.front().due_ns);
    if (!lockstep && s.running) until = std::min(until, s.next_tick_ns);
    if (s.armed && watchdog_ns > 0) until = std::min(until, s.last_command_ns + watchdog_ns);
    wait_readable(fd_, until);

    for (;;) {
      SocketAddress from;
      from.length = sizeof(from.storage);
      const ssize_t n = ::recvfrom(fd_, buf, sizeof(buf), MSG_DONTWAIT, reinterpret_cast<sockaddr*>(&from.storage),
                                   &from.length);
      if (n < 0) break;
      from.family = from.storage.ss_family;
      const auto in = decode({buf, static_cast<std::size_t>(n)});
      if (!in) {
        ++s.rejected;
        continue;
      }
      const std::int64_t now = monotonic_ns();
      switch (in->type) {
        case MsgType::kBegin: {
          if (!(in->dt_s > 0.0) || !std::isfinite(in->dt_s) || in->dt_s > 10.0) {
            ++s.rejected;  // a begin without a usable period starts nothing
            break;
          }
          ++s.begins;
          if (s.backend.delay_samples > 0 || s.backend.resonance.enabled())
            s.stage = SimulatedStage(s.backend, in->dt_s);  // the mode's exact discretisation needs dt
          s.dt = in->dt_s;
          const double c = std::min(static_cast<double>(in->dac_code), s.dac.max_code());
          s.stage.reset(in->seed, s.dac.value(c));  // plant-and-paper.md §3: at rest for the held voltage
          s.dac_code = static_cast<std::uint32_t>(c);
          s.applied_u = s.dac.value(c);
          s.y = s.stage.read();  // sample 0
          s.running = s.armed = true;
          s.tripped = s.safe = false;
          s.last_command_ns = now;
          s.next_tick_ns = now + static_cast<std::int64_t>(std::llround(s.dt * 1e9));
          reply(MsgType::kBeginAck, *in, from);
          break;
        }
        case MsgType::kCommand: {
          if (!s.running) break;  // no run: nothing to command (the host's begin will come)
          ++s.commands;
          if (!s.tripped && !s.safe) {
            s.last_command_ns = now;
            s.apply(in->dac_code);
          }
          if (lockstep) {  // plant-and-paper.md §2 steps 3-5 then 1: DAC, advance one sample, measure
            s.stage.advance(s.dt, 0.0);
            s.y = s.stage.read();
          }
          reply(MsgType::kReply, *in, from);
          break;
        }
        case MsgType::kSafe: {
          ++s.safes;
          s.apply(in->dac_code);
          s.safe = true;
          s.armed = false;
          reply(MsgType::kSafeAck, *in, from);
          break;
        }
        default:
          ++s.rejected;  // a reply type sent to the far side
      }
    }

    const std::int64_t now = monotonic_ns();
    while (!s.pending.empty() && s.pending.front().due_ns <= now) {
      send_now(s.pending.front().bytes, s.pending.front().to);
      s.pending.pop_front();
    }
    if (!lockstep && s.running) {
      const auto dt_ns = static_cast<std::int64_t>(std::llround(s.dt * 1e9));
      if (now - s.next_tick_ns > 100 * dt_ns) s.next_tick_ns = now;  // far behind (suspended): resync
      while (s.next_tick_ns <= now) {
        s.stage.advance(s.dt, 0.0);
        s.y = s.stage.read();
        s.next_tick_ns += dt_ns;
      }
    }
    if (s.armed && watchdog_ns > 0 && now - s.last_command_ns >= watchdog_ns) {
      s.armed = false;
      s.tripped = true;
      ++s.trips;
      s.apply(static_cast<std::uint32_t>(s.dac.code(options_.safe_u)));
      if (on_event_) {
        std::ostringstream line;
        line << "plantd: watchdog: no command for " << options_.watchdog_ms << " ms, output safe at "
             << s.applied_u.load() << " V (DAC code " << s.dac_code << ")";
        on_event_(line.str());
      }
    }
  }
}

}  // namespace pealab::hil

// UdpStageIo against an in-process PlantEmulator: the lockstep link equals the in-process
// SimulatedStage bit for bit; drops and delays are counted as lost and late; clear errors.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <cmath>
#include <thread>

#include "backend/simulated_stage.hpp"
#include "control/controller.hpp"
#include "hil/plant_emulator.hpp"
#include "hil/protocol.hpp"
#include "hil/udp_socket.hpp"
#include "presets/presets.hpp"
#include "stages/backends/udp/udp_stage_io.hpp"
#include "signal/reference.hpp"

namespace {

using namespace pealab;
using namespace pealab::hil;
using pealab::stages::udp::UdpSettings;
using pealab::stages::udp::UdpStageIo;

constexpr std::int64_t kSecond = 1'000'000'000;

PlantEmulatorOptions lockstep_options() {
  PlantEmulatorOptions o;
  o.listen = "127.0.0.1:0";
  o.mode = EmulatorMode::kLockstep;
  o.noise_std_um = 0.02;  // noise on: the seed must travel with begin
  o.watchdog_ms = 0;
  return o;
}

UdpSettings settings_for(const PlantEmulator& emu) {
  UdpSettings s;
  s.address = emu.address();
  return s;
}

// The committed tuned gains (server/presets/tuned): the loop tracks instead of chattering.
std::unique_ptr<Controller> make(std::string_view type) {
  const ControllerInfo* info = find_controller(type);
  const auto tuned = presets::tuned_params(type);
  return info->create(tuned ? *tuned : default_params(*info));
}

// The same closed loop as core's Experiment (read -> control -> write -> advance), once on the
// in-process SimulatedStage and once through the link; every value compared with ==.
TEST(UdpLink, LockstepRunEqualsTheInProcessSimulationBitForBit) {
  for (std::string_view type : {"olnn_smc", "pid_dob"}) {
    PlantEmulator emu(lockstep_options());
    emu.start();
    UdpStageIo io(settings_for(emu), stages::Calibration{});
    io.open();
    SimulatedStage sim(PeaStage::default_params(), 0.02, true);

    const double dt = 2e-4;
    const std::uint64_t seed = 42;
    ReferenceConfig rc;  // the default reference: 2 um sine at 1 Hz around 5 um
    const Reference ref(rc);
    const auto& p = PeaStage::default_params();
    const double u_hold = sim.dac(ref.at(0.0).xd * p[PeaStage::kK] / p[PeaStage::kA]);
    ASSERT_EQ(io.dac(u_hold), u_hold);
    sim.reset(seed, u_hold);
    io.begin(seed, u_hold, dt);
    auto c_sim = make(type), c_io = make(type);
    c_sim->reset(dt, u_hold);
    c_io->reset(dt, u_hold);

    const int n = 3000;
    int saturated = 0;
    for (int k = 0; k < n; ++k) {
      const double t = k * dt;
      const double y_sim = sim.read();
      const auto s = io.read(k, pealab::hil::monotonic_ns() + kSecond);
      ASSERT_TRUE(s.ok) << type << " sample " << k;
      ASSERT_EQ(s.x_um, y_sim) << type << " measured x differs at sample " << k;
      const Setpoint r = ref.at(t);
      const double u_cmd_sim = c_sim->step({t, y_sim}, r);
      const double u_cmd_io = c_io->step({t, s.x_um}, r);
      ASSERT_EQ(u_cmd_io, u_cmd_sim) << k;
      const double u_sim = sim.write(u_cmd_sim);
      const double u_io = io.write(k, u_cmd_io);
      ASSERT_EQ(u_io, u_sim) << type << " applied u differs at sample " << k;
      saturated += (u_sim == 0.0 || u_sim == 10.0);
      sim.advance(dt, 0.0);
    }
    ASSERT_TRUE(io.read(n, pealab::hil::monotonic_ns() + kSecond).ok);  // the last command's reply
    const auto c = io.counters();
    EXPECT_EQ(c.sent, n);
    EXPECT_EQ(c.received, n + 1);
    EXPECT_EQ(c.lost, 0);
    EXPECT_EQ(c.late, 0);
    EXPECT_LT(saturated, n / 2) << "most commands inside the DAC range: the measurement feeds back";
    EXPECT_EQ(emu.stats().commands, n);
    EXPECT_NE(io.last_status() & kLockstep, 0u);
    io.close();
  }
}

// The realistic stage's delay and structural mode behind the link: still bit for bit the
// in-process SimulatedStage with the same options.
TEST(UdpLink, LockstepRealisticStageEqualsTheInProcessSimulation) {
  PlantEmulatorOptions o = lockstep_options();
  o.noise_std_um = 0.0015;
  o.delay_samples = 1;
  o.resonance_hz = 1000.0;
  o.resonance_damping = 0.02;
  PlantEmulator emu(o);
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.open();
  BackendConfig b;
  b.noise_std = o.noise_std_um;
  b.delay_samples = o.delay_samples;
  b.resonance = {o.resonance_hz, o.resonance_damping};
  const double dt = 2e-4;
  SimulatedStage sim(b, dt);
  const Reference ref(ReferenceConfig{});
  const auto& p = PeaStage::default_params();
  const double u_hold = sim.dac(ref.at(0.0).xd * p[PeaStage::kK] / p[PeaStage::kA]);
  sim.reset(7, u_hold);
  io.begin(7, u_hold, dt);
  auto c_sim = make("pid_dob"), c_io = make("pid_dob");
  c_sim->reset(dt, u_hold);
  c_io->reset(dt, u_hold);
  for (int k = 0; k < 2000; ++k) {
    const double t = k * dt;
    const double y_sim = sim.read();
    const auto s = io.read(k, pealab::hil::monotonic_ns() + kSecond);
    ASSERT_TRUE(s.ok) << k;
    ASSERT_EQ(s.x_um, y_sim) << "measured x differs at sample " << k;
    const Setpoint r = ref.at(t);
    // The host reports the DAC value it commanded; the stage applies it a sample later.
    const double u_cmd = c_sim->step({t, y_sim}, r);
    ASSERT_EQ(io.write(k, c_io->step({t, s.x_um}, r)), sim.dac(u_cmd)) << k;
    sim.write(u_cmd);
    sim.advance(dt, 0.0);
  }
  io.close();
  emu.stop();
  EXPECT_THROW(PlantEmulator([] { auto x = lockstep_options(); x.delay_samples = -1; return x; }()), std::invalid_argument);
  EXPECT_THROW(PlantEmulator([] { auto x = lockstep_options(); x.resonance_damping = 0; return x; }()), std::invalid_argument);
}

// Free-running: replies come at once with the latest sample; the DAC holds; round trips known.
TEST(UdpLink, FreeModeAnswersEveryCommandWithARoundTrip) {
  PlantEmulatorOptions o = lockstep_options();
  o.mode = EmulatorMode::kFree;
  PlantEmulator emu(o);
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.open();
  io.begin(1, 5.0, 1e-3);
  double first = 0.0, last = 0.0;
  for (int k = 0; k < 200; ++k) {
    const auto s = io.read(k, monotonic_ns() + kSecond);
    ASSERT_TRUE(s.ok) << k;
    EXPECT_GE(s.round_trip_ns, 0);
    if (k == 0) first = s.x_um;
    last = s.x_um;
    io.write(k, 8.0);
    std::this_thread::sleep_for(std::chrono::microseconds(500));
  }
  EXPECT_GT(last, first + 1.0) << "the stage moves toward the held 8 V on its own clock";
  EXPECT_DOUBLE_EQ(emu.stats().applied_u, io.dac(8.0));
  EXPECT_EQ(io.counters().lost, 0);
}

TEST(UdpLink, DroppedRepliesAreCountedLost) {
  PlantEmulatorOptions o = lockstep_options();
  o.drop = 0.3;
  o.seed = 7;
  PlantEmulator emu(o);
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.set_begin_timeout(5.0);  // the begin ack can be dropped too: begin resends
  io.open();
  io.begin(1, 5.0, 2e-4);
  const int n = 400;
  for (int k = 0; k < n; ++k) {
    (void)io.read(k, monotonic_ns() + 20'000'000);  // 20 ms: loopback answers well within
    io.write(k, 5.0);
  }
  (void)io.read(n, monotonic_ns() + 20'000'000);
  const auto c = io.counters();
  const auto st = emu.stats();
  EXPECT_EQ(c.sent, n);
  EXPECT_GT(c.lost, 40);  // ~120 expected at P = 0.3
  EXPECT_LT(c.lost, 200);
  EXPECT_EQ(c.received + c.lost, n + 1);  // every sample either measured or lost
  // Every command's reply that was not dropped was received in time (k = 0 came from begin).
  EXPECT_EQ(c.lost, st.dropped - (st.begins - 1));
  EXPECT_EQ(c.late, 0);
}

TEST(UdpLink, DelayedRepliesAreCountedLateAndTheirSamplesLost) {
  PlantEmulatorOptions o = lockstep_options();
  o.delay_us = 50'000;
  PlantEmulator emu(o);
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.open();
  io.begin(1, 5.0, 1e-3);  // begin waits up to 1 s: a 50 ms delay is fine
  const int n = 20;
  for (int k = 0; k < n; ++k) {
    const auto s = io.read(k, monotonic_ns() + 1'000'000);  // 1 ms per sample << 50 ms delay
    if (k == 0) EXPECT_TRUE(s.ok);
    io.write(k, 5.0);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(150));  // every delayed reply has landed
  const auto last = io.read(n, monotonic_ns() + 1'000'000);
  EXPECT_TRUE(last.ok) << "the reply to the last command arrived before this read";
  EXPECT_GE(last.round_trip_ns, 50'000'000) << "the round trip includes the injected delay";
  const auto c = io.counters();
  EXPECT_GE(c.lost, n - 3);  // samples 1..n-1 had no reply by their deadline (a stall may excuse a few)
  EXPECT_LE(c.lost, n - 1);
  EXPECT_EQ(c.late, c.lost);  // ... and each of those replies arrived later and was discarded
  EXPECT_EQ(c.received + c.lost, n + 1);
}

TEST(UdpLink, AReplyTimeoutShorterThanTheDeadlineEndsTheWait) {
  PlantEmulatorOptions o = lockstep_options();
  o.delay_us = 200'000;
  PlantEmulator emu(o);
  emu.start();
  UdpSettings s = settings_for(emu);
  s.reply_timeout_s = 0.01;
  UdpStageIo io(s, stages::Calibration{});
  io.open();
  io.begin(1, 5.0, 1e-3);
  io.write(0, 5.0);
  const auto t0 = monotonic_ns();
  EXPECT_FALSE(io.read(1, t0 + 5 * kSecond).ok);
  EXPECT_LT(monotonic_ns() - t0, 2 * kSecond) << "waited for the deadline, not the reply timeout";
}

TEST(UdpLink, MalformedRepliesAreRejectedNotTaken) {
  // A fake far side that answers begin properly, then sends garbage before the real reply.
  PlantEmulatorOptions o = lockstep_options();
  PlantEmulator emu(o);
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.open();
  io.begin(1, 5.0, 1e-3);
  EXPECT_EQ(io.rejected(), 0);
  // Garbage to the emulator is rejected there and never answered.
  const SocketAddress a = resolve_address(emu.address(), "test");
  const int fd = ::socket(a.family, SOCK_DGRAM, 0);
  const char junk[] = "not a pealab packet";
  ::sendto(fd, junk, sizeof(junk), 0, reinterpret_cast<const sockaddr*>(&a.storage), a.length);
  Bytes reply_typed = encode(Packet{MsgType::kReply});  // a reply type sent to the far side
  ::sendto(fd, reply_typed.data(), reply_typed.size(), 0, reinterpret_cast<const sockaddr*>(&a.storage), a.length);
  ::close(fd);
  for (int i = 0; i < 100 && emu.stats().rejected < 2; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_EQ(emu.stats().rejected, 2);
  io.write(0, 5.0);
  EXPECT_TRUE(io.read(1, monotonic_ns() + kSecond).ok);
}

TEST(UdpLink, NothingListeningIsAClearBeginError) {
  int port = 0;
  {  // a port that was free a moment ago
    PlantEmulatorOptions o = lockstep_options();
    PlantEmulator emu(o);
    port = emu.port();
  }
  UdpSettings s;
  s.address = "127.0.0.1:" + std::to_string(port);
  UdpStageIo io(s, stages::Calibration{});
  io.set_begin_timeout(0.3);
  io.open();
  try {
    io.begin(1, 0.0, 2e-4);
    FAIL() << "begin() returned without a far side";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find(s.address), std::string::npos) << what;
    EXPECT_NE(what.find("no begin acknowledgement"), std::string::npos) << what;
  }
}

TEST(UdpLink, BadAddressesAreClearErrors) {
  for (const char* bad : {"localhost", "127.0.0.1:", "127.0.0.1:99999", "127.0.0.1:0", ":9750", "127.0.0.1:abc"}) {
    UdpSettings s;
    s.address = bad;
    try {
      UdpStageIo io(s, stages::Calibration{});
      ADD_FAILURE() << bad << " accepted";
    } catch (const std::invalid_argument& e) {
      EXPECT_NE(std::string(e.what()).find("HOST:PORT"), std::string::npos) << e.what();
    }
  }
  PlantEmulatorOptions o = lockstep_options();
  o.drop = 1.5;
  EXPECT_THROW(PlantEmulator{o}, std::invalid_argument);
}

TEST(UdpLink, DefaultCalibrationMatchesTheReferenceStagesConverters) {
  const auto p = PeaStage::default_params();
  const stages::Calibration c;
  EXPECT_EQ(c.dac.v_min, p[PeaStage::kUMin]);
  EXPECT_EQ(c.dac.v_max, p[PeaStage::kUMax]);
  EXPECT_EQ(c.dac.bits, p[PeaStage::kDacBits]);
  EXPECT_EQ(c.adc.v_min * c.um_per_v + c.offset_um, p[PeaStage::kXMin]);
  EXPECT_EQ(c.adc.v_max * c.um_per_v + c.offset_um, p[PeaStage::kXMax]);
  EXPECT_EQ(c.adc.bits, p[PeaStage::kAdcBits]);
}

TEST(UdpLink, WatchdogTakesTheOutputSafeWhenCommandsStop) {
  PlantEmulatorOptions o = lockstep_options();
  o.watchdog_ms = 50;
  o.safe_u = 1.0;
  std::atomic<int> lines{0};
  std::string line;
  PlantEmulator emu(o, [&](const std::string& l) {
    line = l;
    lines.fetch_add(1);
  });
  emu.start();
  UdpStageIo io(settings_for(emu), stages::Calibration{});
  io.open();
  io.begin(1, 5.0, 1e-3);
  for (int k = 0; k < 20; ++k) {
    (void)io.read(k, monotonic_ns() + kSecond);
    io.write(k, 7.0);
  }
  EXPECT_DOUBLE_EQ(emu.stats().applied_u, io.dac(7.0));
  for (int i = 0; i < 400 && lines.load() == 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(lines.load(), 1);
  EXPECT_NE(line.find("watchdog"), std::string::npos);
  EXPECT_NE(line.find("safe"), std::string::npos);
  EXPECT_DOUBLE_EQ(emu.stats().applied_u, io.dac(1.0));
  // Commands after the trip are answered but not applied, and flagged.
  (void)io.read(20, monotonic_ns() + kSecond);
  io.write(20, 7.0);
  const auto s = io.read(21, monotonic_ns() + kSecond);
  EXPECT_TRUE(s.ok);
  EXPECT_NE(s.status & kWatchdogSafe, 0u);
  ASSERT_NE(s.far_fault, nullptr);  // what the safety layer faults the run with
  EXPECT_STREQ(s.far_fault, "far side: watchdog tripped, output safe");
  EXPECT_NE(s.applied_code, s.commanded_code);  // the far side applies safe_u, not the command
  EXPECT_DOUBLE_EQ(emu.stats().applied_u, io.dac(1.0));
  std::this_thread::sleep_for(std::chrono::milliseconds(120));
  EXPECT_EQ(lines.load(), 1) << "one line per trip";
  // A run ends with hold_safe (kSafe, confirmed by its ack): no watchdog trip after a normal end.
  io.begin(2, 5.0, 1e-3);
  const auto safe = io.hold_safe(5.0, 0.5);
  ASSERT_TRUE(safe.has_value());
  EXPECT_EQ(safe->far_fault, nullptr) << "idle, the safe state is not a fault";
  EXPECT_EQ(safe->applied_code, safe->commanded_code);
  io.close();
  std::this_thread::sleep_for(std::chrono::milliseconds(150));
  EXPECT_EQ(lines.load(), 1);
  EXPECT_EQ(emu.stats().safes, 1);
}

}  // namespace

#pragma once
// UdpStageIo: the `udp` stage backend, the host side of the hardware-in-the-loop protocol
// (hil/protocol.hpp) to `pealab plantd` or a microcontroller/FPGA in front of a real stage.
#include <atomic>
#include <cstdint>
#include <string>

#include "hil/code_converter.hpp"
#include "hil/udp_socket.hpp"
#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::hil {

class UdpStageIo final : public stages::StageIo {
 public:
  /// Nothing is opened yet; a bad address or calibration throws std::invalid_argument here.
  UdpStageIo(stages::UdpSettings settings, stages::Calibration calibration);
  ~UdpStageIo() override;
  UdpStageIo(const UdpStageIo&) = delete;
  UdpStageIo& operator=(const UdpStageIo&) = delete;

  /// A connected UDP socket to settings.address; throws std::runtime_error naming it.
  void open() override;
  /// Sends kBegin (seed, DAC code of u_hold, dt) and waits for kBeginAck, resending every
  /// 100 ms, for `begin_timeout_s` in all; its measurement is sample 0. Throws on timeout.
  void begin(std::uint64_t seed, double u_hold, double dt_s) override;
  /// k = 0: begin's measurement. k > 0: waits (ppoll) for the reply to command k-1 until
  /// `deadline_ns` (or until reply_timeout_s after that command was sent, when earlier);
  /// replies to older commands are discarded and counted late; nothing by then is lost.
  stages::IoSample read(std::int64_t k, std::int64_t deadline_ns) noexcept override;
  /// Sends kCommand (seq k, DAC code of u_v, the send time); returns the code's volts.
  double write(std::int64_t k, double u_v) noexcept override;
  double dac(double u_v) const noexcept override { return dac_.quantize(u_v); }
  stages::IoCounters counters() const noexcept override;
  /// Sends kSafe holding the last commanded DAC code (the run ramped to safe_u already), so the
  /// far side disarms its watchdog; then closes the socket. Best effort, never throws.
  void close() noexcept override;
  std::string describe() const override { return "udp " + settings_.address; }

  /// Sends kSafe with the DAC code of u_v now (best effort: the far side acks, nobody waits).
  void send_safe(double u_v) noexcept;
  /// The far side's status flags of the last matched reply (protocol.hpp Status).
  std::uint32_t last_status() const noexcept { return last_status_.load(std::memory_order_relaxed); }
  /// Datagrams dropped for a wrong size/magic/version/type since begin().
  std::int64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  /// How long begin() waits for its acknowledgement in all (default 1 s).
  void set_begin_timeout(double seconds) noexcept { begin_timeout_s_ = seconds; }

 private:
  stages::UdpSettings settings_;
  stages::Calibration calibration_;
  CodeConverter dac_, adc_;
  SocketAddress peer_;
  int fd_ = -1;
  double begin_timeout_s_ = 1.0;
  std::atomic<std::uint32_t> last_code_{0};  // send_safe() may come from another thread (e-stop)
  bool begun_ = false;
  stages::IoSample sample0_;
  std::int64_t last_send_ns_ = 0;
  std::atomic<std::int64_t> sent_{0}, received_{0}, late_{0}, lost_{0}, rejected_{0};
  std::atomic<std::uint32_t> last_status_{0};
};

}  // namespace pealab::hil

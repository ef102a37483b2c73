#pragma once
// UdpStageIo: the `udp` stage backend, the host side of the hardware-in-the-loop protocol
// (hil/protocol.hpp) to `pealab plantd` or a microcontroller/FPGA in front of a real stage.
// Every reply's status word is decoded into IoSample: a fault flag into `far_fault` (a static
// reason naming it), the ADC's first/last code into `at_rail`, and the DAC code the far side
// applies beside the code it answers, so the safety layer can check each sample.
#include <atomic>
#include <cstdint>
#include <string>

#include "hil/udp_socket.hpp"
#include "stages/backends/udp/code_converter.hpp"
#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages::udp {

/// The `udp` backend's settings (stages file: `address`, `reply_timeout`).
struct UdpSettings {
  std::string address = "127.0.0.1:9750";  ///< HOST:PORT of the far side
  double reply_timeout_s = -1.0;           ///< wait for a reply at most this; < 0: until the next deadline
};

/// The reason a reply's status word faults a run (during a run) or an idle check, nullptr when
/// it reports nothing wrong. Idle, the safe and watchdog states are expected, not faults. The
/// ADC-overrange flag with the code at the ADC's rail is the rail itself (IoSample::at_rail, the
/// host sees it); with a code inside the range it is the far side's own word, a fault.
const char* status_fault(std::uint32_t status, bool in_run, bool code_at_rail) noexcept;

class UdpStageIo final : public StageIo {
 public:
  /// Nothing is opened yet; a bad address or calibration throws std::invalid_argument here.
  UdpStageIo(UdpSettings settings, Calibration calibration);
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
  /// replies to older commands are discarded and counted late (but a fault flag in one is
  /// reported with this sample: the far side's state is news whenever it comes); nothing by then
  /// is lost.
  IoSample read(std::int64_t k, std::int64_t deadline_ns) noexcept override;
  /// Sends kCommand (seq k, DAC code of u_v, the send time); returns the code's volts.
  double write(std::int64_t k, double u_v) noexcept override;
  double dac(double u_v) const noexcept override { return dac_.quantize(u_v); }
  double dac_within(double u_v, double lo, double hi) const noexcept override;
  /// Sends kSafe with the DAC code of u_v (resent every 50 ms) until a kSafeAck comes back or
  /// `timeout_s` passes. The ack's flags are judged as an idle far side's.
  std::optional<IoSample> hold_safe(double u_v, double timeout_s) noexcept override;
  double min_read_window_s() const noexcept override { return settings_.reply_timeout_s > 0 ? settings_.reply_timeout_s : 0.0; }
  IoCounters counters() const noexcept override;
  /// Closes the socket (nothing is sent: the run ended with hold_safe already).
  void close() noexcept override;
  std::string describe() const override { return "udp " + settings_.address; }

  /// The far side's status flags of the last matched reply (protocol.hpp Status).
  std::uint32_t last_status() const noexcept { return last_status_.load(std::memory_order_relaxed); }
  /// Datagrams dropped for a wrong size/magic/version/type since begin().
  std::int64_t rejected() const noexcept { return rejected_.load(std::memory_order_relaxed); }
  /// How long begin() waits for its acknowledgement in all (default 1 s).
  void set_begin_timeout(double seconds) noexcept { begin_timeout_s_ = seconds; }

 private:
  IoSample lost() noexcept;
  IoSample decode_measurement(std::uint32_t status, std::uint32_t adc_code, std::uint32_t dac_code,
                              std::int64_t round_trip_ns, bool in_run) const noexcept;

  UdpSettings settings_;
  Calibration calibration_;
  CodeConverter dac_, adc_;
  hil::SocketAddress peer_;
  int fd_ = -1;
  double begin_timeout_s_ = 1.0;
  std::atomic<std::uint32_t> last_code_{0};  // the code of the last command, begin or safe sent
  IoSample sample0_;
  std::int64_t last_send_ns_ = 0;
  std::atomic<std::int64_t> sent_{0}, received_{0}, late_{0}, lost_{0}, rejected_{0};
  std::atomic<std::uint32_t> last_status_{0};
  const char* late_fault_ = nullptr;  // a fault flag seen in a late reply, reported with the next sample
};

}  // namespace pealab::stages::udp

// The `udp` stage backend's descriptor: a far side behind the hardware-in-the-loop protocol
// (hil/protocol.hpp): `pealab plantd`, or a microcontroller/FPGA in front of a real stage.
#include <algorithm>
#include <array>

#include "json/experiment_json.hpp"
#include "stages/backends/udp/udp_stage_io.hpp"
#include "stages/stage_backend.hpp"

namespace pealab::stages::udp {
namespace {

using nlohmann::json;
using Field = SettingField;

constexpr std::array<SettingField, 2> kFields{{
    {"address", Field::Kind::kString, Field::Presence::kRequired, "", 0, 300, 0, "", {},
     "HOST:PORT of the far side (IPv4, [IPv6] or a host name; port 1..65535)"},
    {"reply_timeout", Field::Kind::kNumber, Field::Presence::kOptional, "s", 1e-6, 1.0, 0, "", {},
     "wait at most this long for each sample's reply; absent: until shortly before the sample's deadline. "
     "Longer than the period trades lost samples for overruns (a lockstep emulator on a loaded machine)"},
}};

struct Settings final : BackendSettings {
  UdpSettings udp;
};

// "HOST:PORT" with an IPv4 address, a bracketed IPv6 address or a host name, and a port 1..65535.
void check_address(const std::string& a, const std::string& path) {
  const auto colon = a.rfind(':');
  const std::string bad = "expected HOST:PORT (e.g. 127.0.0.1:9750, port 1..65535), got \"" + a + "\"";
  if (colon == std::string::npos || colon == 0 || colon + 1 >= a.size()) throw pealab::json::ConfigError(path, bad);
  const std::string port = a.substr(colon + 1);
  if (port.size() > 5 || !std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw pealab::json::ConfigError(path, bad);
  const int p = std::stoi(port);
  if (p < 1 || p > 65535) throw pealab::json::ConfigError(path, bad);
}

std::shared_ptr<const BackendSettings> parse(const json& f, const std::string& path) {
  auto s = std::make_shared<Settings>();
  s->udp.address = f.at("address").get<std::string>();
  check_address(s->udp.address, path.empty() ? "address" : path + ".address");
  if (!f.at("reply_timeout").is_null()) s->udp.reply_timeout_s = f.at("reply_timeout").get<double>();
  return s;
}

json to_json(const BackendSettings& b) {
  const auto& s = static_cast<const Settings&>(b).udp;
  json j = {{"address", s.address}};
  j["reply_timeout"] = s.reply_timeout_s > 0 ? json(s.reply_timeout_s) : json(nullptr);
  return j;
}

std::unique_ptr<StageIo> make_io(const BackendSettings& b, const Calibration& c) {
  return std::make_unique<UdpStageIo>(static_cast<const Settings&>(b).udp, c);
}

}  // namespace
}  // namespace pealab::stages::udp

namespace pealab::stages::backends {
/// Called once by the generated list of this build's backends (backends.cmake); a problem is
/// recorded (stage_backend_errors), never thrown.
void register_udp() {
  using namespace udp;
  StageBackendRegistrar({"udp", "UDP hardware-in-the-loop link",
                          "a far side speaking pealab's 56-byte UDP protocol: pealab plantd, or a "
                          "microcontroller or FPGA in front of the amplifier and sensor",
                          kFields, &parse, &to_json, &make_io});
}
}  // namespace pealab::stages::backends

// The `comedi` stage backend's descriptor: a DAQ board through Debian's libcomedi, one analog
// output to the amplifier and one analog input from the sensor.
#include <array>

#include "json/experiment_json.hpp"
#include "stages/backends/comedi/comedi_stage_io.hpp"
#include "stages/stage_backend.hpp"

namespace pealab::stages::comedi {
namespace {

using nlohmann::json;
using Field = SettingField;
using K = Field::Kind;
using P = Field::Presence;

constexpr std::array<std::string_view, 4> kArefs{"ground", "common", "diff", "other"};

constexpr std::array<SettingField, 8> kFields{{
    {"device", K::kString, P::kRequired, "", 0, 300, 0, "", {}, "the board's device file, e.g. /dev/comedi0"},
    {"ao_subdevice", K::kInteger, P::kDefault, "", -1, 255, -1, "", {},
     "analog output subdevice to the amplifier; -1 = the board's first AO subdevice"},
    {"ao_channel", K::kInteger, P::kDefault, "", 0, 255, 0, "", {}, "analog output channel"},
    {"ao_range", K::kInteger, P::kDefault, "", 0, 255, 0, "", {}, "analog output range index (comedi_get_range)"},
    {"ai_subdevice", K::kInteger, P::kDefault, "", -1, 255, -1, "", {},
     "analog input subdevice from the sensor; -1 = the board's first AI subdevice"},
    {"ai_channel", K::kInteger, P::kDefault, "", 0, 255, 0, "", {}, "analog input channel"},
    {"ai_range", K::kInteger, P::kDefault, "", 0, 255, 0, "", {}, "analog input range index"},
    {"ai_aref", K::kString, P::kDefault, "", 0, 16, 0, "ground", kArefs, "analog input reference"},
}};

struct Settings final : BackendSettings {
  ComediSettings comedi;
};

std::shared_ptr<const BackendSettings> parse(const json& f, const std::string& path) {
  auto s = std::make_shared<Settings>();
  auto& c = s->comedi;
  c.device = f.at("device").get<std::string>();
  if (c.device.empty() || c.device[0] != '/')
    throw pealab::json::ConfigError(path.empty() ? "device" : path + ".device", "expected an absolute device path, e.g. /dev/comedi0");
  c.ao_subdevice = f.at("ao_subdevice").get<int>();
  c.ao_channel = f.at("ao_channel").get<int>();
  c.ao_range = f.at("ao_range").get<int>();
  c.ai_subdevice = f.at("ai_subdevice").get<int>();
  c.ai_channel = f.at("ai_channel").get<int>();
  c.ai_range = f.at("ai_range").get<int>();
  c.ai_aref = f.at("ai_aref").get<std::string>();
  return s;
}

json to_json(const BackendSettings& b) {
  const auto& c = static_cast<const Settings&>(b).comedi;
  return {{"device", c.device},         {"ao_subdevice", c.ao_subdevice}, {"ao_channel", c.ao_channel},
          {"ao_range", c.ao_range},     {"ai_subdevice", c.ai_subdevice}, {"ai_channel", c.ai_channel},
          {"ai_range", c.ai_range},     {"ai_aref", c.ai_aref}};
}

std::unique_ptr<StageIo> make_io(const BackendSettings& b, const Calibration& c) {
  return std::make_unique<ComediStageIo>(static_cast<const Settings&>(b).comedi, c);
}

}  // namespace
}  // namespace pealab::stages::comedi

namespace pealab::stages::backends {
/// Called once by the generated list of this build's backends (backends.cmake); a problem is
/// recorded (stage_backend_errors), never thrown.
void register_comedi() {
  using namespace comedi;
  StageBackendRegistrar({"comedi", "Comedi DAQ board",
                          "a data acquisition board through libcomedi: one analog output drives the "
                          "amplifier, one analog input reads the sensor",
                          kFields, &parse, &to_json, &make_io});
}
}  // namespace pealab::stages::backends

#include "stages/stage_registry.hpp"

#include <algorithm>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string_view>

#include "json/experiment_json.hpp"
#include "json/json_body.hpp"

namespace pealab::stages {

using nlohmann::json;
using pealab::json::ConfigError;

namespace {

std::string join(const std::string& path, std::string_view key) {
  return path.empty() ? std::string(key) : path + "." + std::string(key);
}

std::string show(const json& v) {
  if (v.is_object()) return "an object";
  if (v.is_array()) return "an array";
  std::string s = v.dump();
  return s.size() > 60 ? s.substr(0, 57) + "..." : s;
}

std::string num(double v) {
  std::ostringstream os;
  os.precision(10);
  os << v;
  return os.str();
}

void require_object(const json& j, const std::string& path) {
  if (!j.is_object()) throw ConfigError(path, "expected an object, got " + show(j));
}

void check_keys(const json& j, const std::string& path, std::initializer_list<std::string_view> allowed,
                const std::string& why = "") {
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (std::find(allowed.begin(), allowed.end(), it.key()) != allowed.end()) continue;
    std::string list;
    for (auto a : allowed) list += (list.empty() ? "" : ", ") + std::string(a);
    throw ConfigError(join(path, it.key()), "unknown field (allowed: " + list + ")" + why);
  }
}

double number(const json& j, const std::string& path, std::string_view key, double def, double lo, double hi,
              std::string_view unit, bool required = false) {
  const std::string p = join(path, key);
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) throw ConfigError(p, "required (a number in [" + num(lo) + ", " + num(hi) + "] " + std::string(unit) + ")");
    return def;
  }
  const std::string range = "[" + num(lo) + ", " + num(hi) + "]" + (unit.empty() ? "" : " " + std::string(unit));
  if (!it->is_number()) throw ConfigError(p, "expected a number in " + range + ", got " + show(*it));
  const double x = it->get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) throw ConfigError(p, show(*it) + " is out of range; allowed " + range);
  return x;
}

int integer(const json& j, const std::string& path, std::string_view key, int def, int lo, int hi) {
  const std::string p = join(path, key);
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return def;
  if (!it->is_number_integer() || it->get<double>() < lo || it->get<double>() > hi)
    throw ConfigError(p, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got " + show(*it));
  return it->get<int>();
}

std::string text(const json& j, const std::string& path, std::string_view key, std::string def, std::size_t max_len,
                 bool required = false) {
  const std::string p = join(path, key);
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) {
    if (required) throw ConfigError(p, "required (a string)");
    return def;
  }
  if (!it->is_string()) throw ConfigError(p, "expected a string, got " + show(*it));
  std::string s = it->get<std::string>();
  if (s.size() > max_len) throw ConfigError(p, "longer than " + std::to_string(max_len) + " characters");
  if (s.find('\0') != std::string::npos) throw ConfigError(p, "contains a NUL character");
  return s;
}

// "HOST:PORT" with an IPv4 address, a bracketed IPv6 address or a host name, and a port 1..65535.
void check_address(const std::string& a, const std::string& path) {
  const auto colon = a.rfind(':');
  const std::string bad = "expected HOST:PORT (e.g. 127.0.0.1:9750, port 1..65535), got \"" + a + "\"";
  if (colon == std::string::npos || colon == 0 || colon + 1 >= a.size()) throw ConfigError(path, bad);
  const std::string port = a.substr(colon + 1);
  if (port.size() > 5 || !std::all_of(port.begin(), port.end(), [](char c) { return c >= '0' && c <= '9'; }))
    throw ConfigError(path, bad);
  const int p = std::stoi(port);
  if (p < 1 || p > 65535) throw ConfigError(path, bad);
}

Converter parse_converter(const json& j, const std::string& path, Converter c) {
  if (j.is_null()) return c;
  require_object(j, path);
  check_keys(j, path, {"bits", "v_min", "v_max"});
  c.bits = integer(j, path, "bits", c.bits, 1, 24);
  c.v_min = number(j, path, "v_min", c.v_min, -1e3, 1e3, "V");
  c.v_max = number(j, path, "v_max", c.v_max, -1e3, 1e3, "V");
  if (c.v_max <= c.v_min) throw ConfigError(join(path, "v_max"), "must be greater than v_min (" + num(c.v_min) + " V)");
  return c;
}

const json& member(const json& j, std::string_view key) {
  static const json kNull;
  auto it = j.find(key);
  return it == j.end() ? kNull : *it;
}

StageConfig parse_stage(const json& j, const std::string& path) {
  require_object(j, path);
  StageConfig s;
  s.name = text(j, path, "name", "", 64, true);
  if (s.name.empty() || !std::all_of(s.name.begin(), s.name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
      }))
    throw ConfigError(join(path, "name"), "expected 1 to 64 characters of A-Z a-z 0-9 - _ ., got \"" + s.name + "\"");
  s.backend = text(j, path, "backend", "", 16, true);
  if (s.backend == "udp") {
    check_keys(j, path, {"name", "backend", "description", "address", "reply_timeout", "calibration", "safety"},
               " for backend \"udp\"");
    s.udp.address = text(j, path, "address", "", 300, true);
    check_address(s.udp.address, join(path, "address"));
    s.udp.reply_timeout_s = number(j, path, "reply_timeout", -1.0, 1e-6, 1.0, "s");
  } else if (s.backend == "comedi") {
    check_keys(j, path,
               {"name", "backend", "description", "device", "ao_subdevice", "ao_channel", "ao_range", "ai_subdevice",
                "ai_channel", "ai_range", "ai_aref", "calibration", "safety"},
               " for backend \"comedi\"");
    s.comedi.device = text(j, path, "device", "", 300, true);
    if (s.comedi.device.empty() || s.comedi.device[0] != '/')
      throw ConfigError(join(path, "device"), "expected an absolute device path, e.g. /dev/comedi0");
    s.comedi.ao_subdevice = integer(j, path, "ao_subdevice", -1, -1, 255);
    s.comedi.ao_channel = integer(j, path, "ao_channel", 0, 0, 255);
    s.comedi.ao_range = integer(j, path, "ao_range", 0, 0, 255);
    s.comedi.ai_subdevice = integer(j, path, "ai_subdevice", -1, -1, 255);
    s.comedi.ai_channel = integer(j, path, "ai_channel", 0, 0, 255);
    s.comedi.ai_range = integer(j, path, "ai_range", 0, 0, 255);
    s.comedi.ai_aref = text(j, path, "ai_aref", "ground", 16);
    if (s.comedi.ai_aref != "ground" && s.comedi.ai_aref != "common" && s.comedi.ai_aref != "diff" &&
        s.comedi.ai_aref != "other")
      throw ConfigError(join(path, "ai_aref"), "expected ground, common, diff or other, got \"" + s.comedi.ai_aref + "\"");
  } else {
    throw ConfigError(join(path, "backend"), "unknown backend " + show(j["backend"]) + " (allowed: udp, comedi)");
  }
  s.description = text(j, path, "description", "", 500);

  const json& cal = member(j, "calibration");
  const std::string cp = join(path, "calibration");
  if (!cal.is_null()) {
    require_object(cal, cp);
    check_keys(cal, cp, {"dac", "adc", "um_per_v", "offset_um"});
    s.calibration.dac = parse_converter(member(cal, "dac"), join(cp, "dac"), s.calibration.dac);
    s.calibration.adc = parse_converter(member(cal, "adc"), join(cp, "adc"), s.calibration.adc);
    s.calibration.um_per_v = number(cal, cp, "um_per_v", 1.0, -1e6, 1e6, "um/V");
    if (s.calibration.um_per_v == 0.0) throw ConfigError(join(cp, "um_per_v"), "must not be 0");
    s.calibration.offset_um = number(cal, cp, "offset_um", 0.0, -1e6, 1e6, "um");
  }

  // Safety: required, every limit spelled out by the admin (no silent defaults for a real stage).
  const json& sf = member(j, "safety");
  const std::string sp = join(path, "safety");
  if (sf.is_null()) throw ConfigError(sp, "required: {u_min, u_max, max_slew, x_min, x_max, safe_u, ramp_time}");
  require_object(sf, sp);
  check_keys(sf, sp, {"u_min", "u_max", "max_slew", "x_min", "x_max", "safe_u", "ramp_time", "max_lost"});
  auto& L = s.safety;
  const auto& dac = s.calibration.dac;
  L.u_min = number(sf, sp, "u_min", 0, dac.v_min, dac.v_max, "V (the DAC's range)", true);
  L.u_max = number(sf, sp, "u_max", 0, dac.v_min, dac.v_max, "V (the DAC's range)", true);
  if (L.u_max <= L.u_min) throw ConfigError(join(sp, "u_max"), "must be greater than u_min (" + num(L.u_min) + " V)");
  L.max_slew = number(sf, sp, "max_slew", 0, 1e-3, 1e9, "V/s", true);
  L.x_min = number(sf, sp, "x_min", 0, -1e6, 1e6, "um", true);
  L.x_max = number(sf, sp, "x_max", 0, -1e6, 1e6, "um", true);
  if (L.x_max <= L.x_min) throw ConfigError(join(sp, "x_max"), "must be greater than x_min (" + num(L.x_min) + " um)");
  L.safe_u = number(sf, sp, "safe_u", 0, L.u_min, L.u_max, "V (inside [u_min, u_max])", true);
  L.ramp_time = number(sf, sp, "ramp_time", 0, 1e-4, 60, "s", true);
  L.max_lost = integer(sf, sp, "max_lost", 5, 1, 10000);
  // The ramp to safe_u is linear over ramp_time: from anywhere in [u_min, u_max] it must obey max_slew.
  if ((L.u_max - L.u_min) / L.ramp_time > L.max_slew * (1 + 1e-12))
    throw ConfigError(join(sp, "ramp_time"), num(L.ramp_time) + " s is too short: a ramp over [u_min, u_max] would need " +
                                                 num((L.u_max - L.u_min) / L.ramp_time) + " V/s, above max_slew (" +
                                                 num(L.max_slew) + " V/s); allowed ramp_time >= " +
                                                 num((L.u_max - L.u_min) / L.max_slew) + " s");
  return s;
}

std::string iso(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

}  // namespace

std::vector<StageConfig> parse_stages(const json& j) {
  require_object(j, "");
  check_keys(j, "", {"stages"});
  const json& a = member(j, "stages");
  if (!a.is_array() || a.empty() || a.size() > 64)
    throw ConfigError("stages", "expected an array of 1 to 64 stage objects, got " + show(a));
  std::vector<StageConfig> out;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const std::string path = "stages[" + std::to_string(i) + "]";
    StageConfig s = parse_stage(a[i], path);
    for (std::size_t k = 0; k < out.size(); ++k)
      if (out[k].name == s.name)
        throw ConfigError(path + ".name", "duplicate stage name \"" + s.name + "\" (also stages[" + std::to_string(k) + "])");
    out.push_back(std::move(s));
  }
  return out;
}

std::vector<StageConfig> load_stages_file(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("", "cannot read the stages file '" + path + "'");
  std::stringstream ss;
  ss << in.rdbuf();
  json j;
  try {
    j = pealab::json::parse_body(ss.str());
  } catch (const ConfigError& e) {
    throw ConfigError(e.field(), std::string("invalid JSON in '") + path + "': " + e.what());
  } catch (const json::exception& e) {
    throw ConfigError("", std::string("invalid JSON in '") + path + "': " + e.what());
  }
  return parse_stages(j);
}

json to_json(const StageConfig& s) {
  const auto conv = [](const Converter& c) { return json{{"bits", c.bits}, {"v_min", c.v_min}, {"v_max", c.v_max}}; };
  json j = {{"name", s.name}, {"backend", s.backend}, {"description", s.description}};
  if (s.backend == "udp") j["address"] = s.udp.address;
  if (s.backend == "comedi") {
    j["device"] = s.comedi.device;
    j["ao"] = {{"subdevice", s.comedi.ao_subdevice}, {"channel", s.comedi.ao_channel}, {"range", s.comedi.ao_range}};
    j["ai"] = {{"subdevice", s.comedi.ai_subdevice}, {"channel", s.comedi.ai_channel}, {"range", s.comedi.ai_range},
               {"aref", s.comedi.ai_aref}};
  }
  j["calibration"] = {{"dac", conv(s.calibration.dac)}, {"adc", conv(s.calibration.adc)},
                      {"um_per_v", s.calibration.um_per_v}, {"offset_um", s.calibration.offset_um}};
  const auto& L = s.safety;
  j["safety"] = {{"u_min", L.u_min},   {"u_max", L.u_max},   {"max_slew", L.max_slew},   {"x_min", L.x_min},
                 {"x_max", L.x_max},   {"safe_u", L.safe_u}, {"ramp_time", L.ramp_time}, {"max_lost", L.max_lost}};
  return j;
}

StageRegistry::StageRegistry(std::vector<StageConfig> stages) : stages_(std::move(stages)), state_(stages_.size()) {}

std::size_t StageRegistry::index(const std::string& name) const {
  for (std::size_t i = 0; i < stages_.size(); ++i)
    if (stages_[i].name == name) return i;
  return std::string::npos;
}

std::vector<std::string> StageRegistry::names() const {
  std::vector<std::string> n;
  for (const auto& s : stages_) n.push_back(s.name);
  return n;
}

const StageConfig* StageRegistry::find(const std::string& name) const {
  const auto i = index(name);
  return i == std::string::npos ? nullptr : &stages_[i];
}

std::optional<StageBusy> StageRegistry::claim(const std::string& name, std::int64_t run_id) {
  const auto i = index(name);
  if (i == std::string::npos) return StageBusy{name, -1};
  std::lock_guard lock(mutex_);
  if (state_[i].run_id != 0) return StageBusy{name, state_[i].run_id};
  state_[i].run_id = run_id == 0 ? -1 : run_id;  // -1: being created
  return std::nullopt;
}

void StageRegistry::set_holder(const std::string& name, std::int64_t run_id) {
  const auto i = index(name);
  if (i == std::string::npos) return;
  std::lock_guard lock(mutex_);
  state_[i].run_id = run_id;
}

void StageRegistry::release(const std::string& name, std::int64_t run_id) {
  const auto i = index(name);
  if (i == std::string::npos) return;
  std::lock_guard lock(mutex_);
  if (state_[i].run_id == run_id || run_id == 0) {
    state_[i].run_id = 0;
    if (state_[i].link != "lost") state_[i].link = "idle";
  }
}

std::int64_t StageRegistry::holder(const std::string& name) const {
  const auto i = index(name);
  if (i == std::string::npos) return 0;
  std::lock_guard lock(mutex_);
  return state_[i].run_id;
}

void StageRegistry::set_link(const std::string& name, const std::string& state, bool contact_now) {
  const auto i = index(name);
  if (i == std::string::npos) return;
  std::lock_guard lock(mutex_);
  state_[i].link = state;
  if (contact_now) state_[i].last_contact = std::chrono::system_clock::now();
}

void StageRegistry::record_estop(json entry) {
  std::lock_guard lock(mutex_);
  estops_.push_back(std::move(entry));
  if (estops_.size() > 20) estops_.erase(estops_.begin());
}

json StageRegistry::to_json() const {
  json out = json::array();
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < stages_.size(); ++i) {
    json j = stages::to_json(stages_[i]);
    j["link"] = state_[i].link;
    j["last_contact"] = state_[i].last_contact ? json(iso(*state_[i].last_contact)) : json(nullptr);
    j["run_id"] = state_[i].run_id > 0 ? json(state_[i].run_id) : json(nullptr);
    out.push_back(std::move(j));
  }
  return {{"stages", std::move(out)}, {"estops", estops_}};
}

}  // namespace pealab::stages

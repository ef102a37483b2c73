#include "stages/stage_registry.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <ctime>
#include <fstream>
#include <sstream>
#include <string_view>

#include "json/experiment_json.hpp"
#include "json/json_body.hpp"
#include "stages/stage_backend.hpp"
#include "stages/stage_fields.hpp"

namespace pealab::stages {

using nlohmann::json;
using pealab::json::ConfigError;

namespace {

using fields::check_keys;
using fields::integer;
using fields::join_path;
using fields::member;
using fields::num;
using fields::number;
using fields::require_object;
using fields::show;
using fields::text;

// The keys every stage entry may have besides its backend's settings.
constexpr std::array<std::string_view, 5> kCommonKeys{"name", "backend", "description", "calibration", "safety"};

std::string backend_names() {
  std::string list;
  for (const auto& b : stage_backends()) list += (list.empty() ? "" : ", ") + std::string(b.name);
  return list.empty() ? "none built in" : list;
}

Converter parse_converter(const json& j, const std::string& path, Converter c) {
  if (j.is_null()) return c;
  require_object(j, path);
  check_keys(j, path, {"bits", "v_min", "v_max"});
  c.bits = static_cast<int>(integer(j, path, "bits", c.bits, 1, 24));
  c.v_min = number(j, path, "v_min", c.v_min, -1e3, 1e3, "V");
  c.v_max = number(j, path, "v_max", c.v_max, -1e3, 1e3, "V");
  if (c.v_max <= c.v_min) throw ConfigError(join_path(path, "v_max"), "must be greater than v_min (" + num(c.v_min) + " V)");
  return c;
}

StageConfig parse_stage(const json& j, const std::string& path) {
  require_object(j, path);
  StageConfig s;
  s.name = text(j, path, "name", "", 64, true);
  if (s.name.empty() || !std::all_of(s.name.begin(), s.name.end(), [](char c) {
        return std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.';
      }))
    throw ConfigError(join_path(path, "name"), "expected 1 to 64 characters of A-Z a-z 0-9 - _ ., got \"" + s.name + "\"");
  s.backend = text(j, path, "backend", "", 16, true);
  const StageBackend* backend = find_stage_backend(s.backend);
  if (!backend)
    throw ConfigError(join_path(path, "backend"), "unknown backend " + show(j["backend"]) + " (allowed: " + backend_names() + ")");
  s.settings = parse_backend_settings(*backend, j, path,
                                      kCommonKeys);
  s.description = text(j, path, "description", "", 500);

  const json& cal = member(j, "calibration");
  const std::string cp = join_path(path, "calibration");
  if (!cal.is_null()) {
    require_object(cal, cp);
    check_keys(cal, cp, {"dac", "adc", "um_per_v", "offset_um"});
    s.calibration.dac = parse_converter(member(cal, "dac"), join_path(cp, "dac"), s.calibration.dac);
    s.calibration.adc = parse_converter(member(cal, "adc"), join_path(cp, "adc"), s.calibration.adc);
    s.calibration.um_per_v = number(cal, cp, "um_per_v", 1.0, -1e6, 1e6, "um/V");
    if (s.calibration.um_per_v == 0.0) throw ConfigError(join_path(cp, "um_per_v"), "must not be 0");
    s.calibration.offset_um = number(cal, cp, "offset_um", 0.0, -1e6, 1e6, "um");
  }

  // Safety: required, every limit spelled out by the admin (no silent defaults for a real stage).
  const json& sf = member(j, "safety");
  const std::string sp = join_path(path, "safety");
  if (sf.is_null()) throw ConfigError(sp, "required: {u_min, u_max, max_slew, x_min, x_max, safe_u, ramp_time}");
  require_object(sf, sp);
  check_keys(sf, sp, {"u_min", "u_max", "max_slew", "x_min", "x_max", "safe_u", "ramp_time", "max_lost", "min_dt"});
  auto& L = s.safety;
  const auto& dac = s.calibration.dac;
  L.u_min = number(sf, sp, "u_min", 0, dac.v_min, dac.v_max, "V (the DAC's range)", true);
  L.u_max = number(sf, sp, "u_max", 0, dac.v_min, dac.v_max, "V (the DAC's range)", true);
  if (L.u_max <= L.u_min) throw ConfigError(join_path(sp, "u_max"), "must be greater than u_min (" + num(L.u_min) + " V)");
  L.max_slew = number(sf, sp, "max_slew", 0, 1e-3, 1e9, "V/s", true);
  L.x_min = number(sf, sp, "x_min", 0, -1e6, 1e6, "um", true);
  L.x_max = number(sf, sp, "x_max", 0, -1e6, 1e6, "um", true);
  if (L.x_max <= L.x_min) throw ConfigError(join_path(sp, "x_max"), "must be greater than x_min (" + num(L.x_min) + " um)");
  L.safe_u = number(sf, sp, "safe_u", 0, L.u_min, L.u_max, "V (inside [u_min, u_max])", true);
  L.ramp_time = number(sf, sp, "ramp_time", 0, 1e-4, 60, "s", true);
  L.max_lost = static_cast<int>(integer(sf, sp, "max_lost", 5, 1, 10000));
  L.min_dt = number(sf, sp, "min_dt", 1e-4, 1e-6, 1.0, "s");
  // A window that covers everything the ADC can report never trips: a sensor pinned at its rail
  // would read as in range. The rail itself faults a run; the window must still be able to.
  const MeasurableRange m = measurable_range(s.calibration);
  if (L.x_min <= m.lo && L.x_max >= m.hi)
    throw ConfigError(join_path(sp, "x_min"),
                      num(L.x_min) + " um with " + join_path(sp, "x_max") + " " + num(L.x_max) +
                          " um covers the whole measurable range [" + num(m.lo) + ", " + num(m.hi) +
                          "] um of calibration.adc (" + num(s.calibration.adc.v_min) + " to " +
                          num(s.calibration.adc.v_max) + " V at " + num(s.calibration.um_per_v) +
                          " um/V), so it could never trip; allowed: x_min above " + num(m.lo) + " um or x_max below " +
                          num(m.hi) + " um");
  // The ramp to safe_u is linear over ramp_time: from anywhere in [u_min, u_max] it must obey max_slew.
  if ((L.u_max - L.u_min) / L.ramp_time > L.max_slew * (1 + 1e-12))
    throw ConfigError(join_path(sp, "ramp_time"), num(L.ramp_time) + " s is too short: a ramp over [u_min, u_max] would need " +
                                                 num((L.u_max - L.u_min) / L.ramp_time) + " V/s, above max_slew (" +
                                                 num(L.max_slew) + " V/s); allowed ramp_time >= " +
                                                 num((L.u_max - L.u_min) / L.max_slew) + " s");
  return s;
}

}  // namespace

std::string iso_time(std::chrono::system_clock::time_point t) {
  const std::time_t tt = std::chrono::system_clock::to_time_t(t);
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count() % 1000;
  std::tm tm{};
  gmtime_r(&tt, &tm);
  char buf[64];
  std::snprintf(buf, sizeof buf, "%04d-%02d-%02dT%02d:%02d:%02d.%03dZ", tm.tm_year + 1900, tm.tm_mon + 1, tm.tm_mday,
                tm.tm_hour, tm.tm_min, tm.tm_sec, static_cast<int>(ms));
  return buf;
}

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
    // e.what() is "field: message"; the rethrown error carries the field once, before the file.
    std::string msg = e.what();
    if (!e.field().empty() && msg.starts_with(e.field() + ": ")) msg.erase(0, e.field().size() + 2);
    throw ConfigError(e.field(), std::string("invalid JSON in '") + path + "': " + msg);
  } catch (const json::exception& e) {
    throw ConfigError("", std::string("invalid JSON in '") + path + "': " + e.what());
  }
  return parse_stages(j);
}

std::unique_ptr<StageIo> make_stage_io(const StageConfig& cfg) {
  const StageBackend* b = find_stage_backend(cfg.backend);
  if (!b || !cfg.settings) throw std::invalid_argument("stage '" + cfg.name + "': backend '" + cfg.backend + "' is not built in");
  return b->make_io(*cfg.settings, cfg.calibration);
}

json to_json(const StageConfig& s) {
  const auto conv = [](const Converter& c) { return json{{"bits", c.bits}, {"v_min", c.v_min}, {"v_max", c.v_max}}; };
  json j = {{"name", s.name}, {"backend", s.backend}, {"description", s.description}};
  if (const StageBackend* b = find_stage_backend(s.backend); b && s.settings) j.update(b->to_json(*s.settings));
  j["calibration"] = {{"dac", conv(s.calibration.dac)}, {"adc", conv(s.calibration.adc)},
                      {"um_per_v", s.calibration.um_per_v}, {"offset_um", s.calibration.offset_um}};
  const auto& L = s.safety;
  j["safety"] = {{"u_min", L.u_min},   {"u_max", L.u_max},   {"max_slew", L.max_slew},   {"x_min", L.x_min},
                 {"x_max", L.x_max},   {"safe_u", L.safe_u}, {"ramp_time", L.ramp_time}, {"max_lost", L.max_lost},
                 {"min_dt", L.min_dt}};
  const MeasurableRange m = measurable_range(s.calibration);
  j["measurable_range"] = {m.lo, m.hi};
  return j;
}

StageRegistry::StageRegistry(std::vector<StageConfig> stages) {
  for (auto& c : stages) stages_.push_back(&configs_.emplace_back(std::move(c)));
  state_.resize(stages_.size());
}

std::size_t StageRegistry::index(const std::string& name) const {
  for (std::size_t i = 0; i < stages_.size(); ++i)
    if (stages_[i]->name == name) return i;
  return std::string::npos;
}

bool StageRegistry::empty() const {
  std::lock_guard lock(mutex_);
  return stages_.empty();
}

std::vector<std::string> StageRegistry::names() const {
  std::lock_guard lock(mutex_);
  std::vector<std::string> n;
  for (const auto* s : stages_) n.push_back(s->name);
  return n;
}

const StageConfig* StageRegistry::find(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  return i == std::string::npos ? nullptr : stages_[i];
}

StageDiff StageRegistry::diff_locked(const std::vector<StageConfig>& next) const {
  StageDiff d;
  for (const auto& c : next) {
    const auto i = index(c.name);
    if (i == std::string::npos)
      d.added.push_back(c.name);
    else if (stages::to_json(*stages_[i]) == stages::to_json(c))
      d.unchanged.push_back(c.name);
    else
      d.changed.push_back(c.name);
  }
  for (const auto* s : stages_)
    if (std::none_of(next.begin(), next.end(), [&](const StageConfig& c) { return c.name == s->name; }))
      d.removed.push_back(s->name);
  return d;
}

StageDiff StageRegistry::diff(const std::vector<StageConfig>& next) const {
  std::lock_guard lock(mutex_);
  return diff_locked(next);
}

StageDiff StageRegistry::replace(std::vector<StageConfig> next) {
  std::lock_guard lock(mutex_);
  StageDiff d = diff_locked(next);
  std::vector<const StageConfig*> stages;
  std::vector<State> state;
  for (auto& c : next) {
    const auto i = index(c.name);
    const bool same = i != std::string::npos && stages::to_json(*stages_[i]) == stages::to_json(c);
    stages.push_back(same ? stages_[i] : &configs_.emplace_back(std::move(c)));
    State st = i == std::string::npos ? State{} : state_[i];
    if (!same) st.link = "idle";  // a new address or device: nothing is known of it yet
    state.push_back(std::move(st));
  }
  stages_ = std::move(stages);
  state_ = std::move(state);
  return d;
}

std::optional<StageBusy> StageRegistry::claim(const std::string& name, std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return StageBusy{name, -1};
  if (state_[i].run_id != 0) return StageBusy{name, state_[i].run_id};
  state_[i].run_id = run_id == 0 ? -1 : run_id;  // -1: being created
  return std::nullopt;
}

void StageRegistry::set_holder(const std::string& name, std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return;
  state_[i].run_id = run_id;
}

void StageRegistry::release(const std::string& name, std::int64_t run_id) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return;
  if (state_[i].run_id == run_id || run_id == 0) {
    state_[i].run_id = 0;
    if (state_[i].link != "lost") state_[i].link = "idle";
  }
}

std::int64_t StageRegistry::holder(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return 0;
  return state_[i].run_id;
}

void StageRegistry::set_link(const std::string& name, const std::string& state, bool contact_now) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return;
  state_[i].link = state;
  if (contact_now) state_[i].last_contact = std::chrono::system_clock::now();
}

void StageRegistry::record_estop(json entry) {
  std::lock_guard lock(mutex_);
  estops_.push_back(std::move(entry));
  if (estops_.size() > 20) estops_.erase(estops_.begin());
}

void StageRegistry::set_latch(const std::string& name, EstopLatch latch) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return;
  state_[i].latch = std::move(latch);
}

EstopLatch StageRegistry::latch(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return {};
  return state_[i].latch;
}

void StageRegistry::set_held(const std::string& name, std::string why) {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return;
  state_[i].held = std::move(why);
}

std::string StageRegistry::held(const std::string& name) const {
  std::lock_guard lock(mutex_);
  const auto i = index(name);
  if (i == std::string::npos) return {};
  return state_[i].held;
}

json StageRegistry::to_json() const {
  json out = json::array();
  std::lock_guard lock(mutex_);
  for (std::size_t i = 0; i < stages_.size(); ++i) {
    json j = stages::to_json(*stages_[i]);
    const State& st = state_[i];
    j["link"] = st.link;
    j["last_contact"] = st.last_contact ? json(iso_time(*st.last_contact)) : json(nullptr);
    j["run_id"] = st.run_id > 0 ? json(st.run_id) : json(nullptr);
    j["estop"] = st.latch.latched ? json{{"latched", true}, {"at", st.latch.at}, {"reason", st.latch.reason},
                                         {"source", st.latch.source}}
                                  : json{{"latched", false}};
    j["held"] = st.held.empty() ? json(nullptr) : json(st.held);
    out.push_back(std::move(j));
  }
  return {{"stages", std::move(out)}, {"estops", estops_}, {"backends", stage_backends_json()}};
}

}  // namespace pealab::stages

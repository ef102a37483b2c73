#include "json/experiment_json.hpp"

#include "json/fields.hpp"

#include "json/json_body.hpp"
#include "json/experiment_schema.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <initializer_list>
#include <sstream>
#include <string_view>

#include "control/controller.hpp"
#include "experiment/reference_period.hpp"
#include "experiment/experiment.hpp"

namespace pealab::json {

using nlohmann::json;

namespace {

double number_value(const json& v, const std::string& path, double lo, double hi, std::string_view unit) {
  std::ostringstream rs;
  rs.precision(10);
  rs << '[' << lo << ", " << hi << ']';
  if (!unit.empty()) rs << ' ' << unit;
  const std::string range = rs.str();
  if (!v.is_number()) {
    std::string msg = "expected a number in ";
    msg += range;
    msg += ", got ";
    msg += show(v);
    throw ConfigError(path, msg);
  }
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi)
    throw ConfigError(path, show(v) + " is out of range; allowed " + range);
  return x;
}

double number(const json& j, const std::string& path, std::string_view key, double def, double lo,
              double hi, std::string_view unit) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return def;
  return number_value(*it, join_path(path, key), lo, hi, unit);
}

std::string string_field(const json& j, const std::string& path, std::string_view key, std::string def) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return def;
  if (!it->is_string()) throw ConfigError(join_path(path, key), "expected a string, got " + show(*it));
  std::string s = it->get<std::string>();
  require_printable(s, join_path(path, key));
  return s;
}

bool bool_field(const json& j, const std::string& path, std::string_view key, bool def) {
  auto it = j.find(key);
  if (it == j.end() || it->is_null()) return def;
  if (!it->is_boolean()) throw ConfigError(join_path(path, key), "expected true or false, got " + show(*it));
  return it->get<bool>();
}

// A number field declared in the experiment table (experiment_schema.cpp).
double number(const json& j, const std::string& path, const FieldSpec& f) {
  const double v = number(j, path, f.name, f.def, f.min, f.max, f.unit);
  if (f.integer && v != std::floor(v))
    throw ConfigError(join_path(path, f.name), "expected an integer in [" + num(f.min) + ", " + num(f.max) + "], got " + num(v));
  return v;
}
const std::vector<FieldSpec>& ref_fields(std::string_view type) { return reference_spec(type)->fields; }

const json& member(const json& j, std::string_view key) {
  static const json kEmpty = json::object();
  auto it = j.find(key);
  return it == j.end() || it->is_null() ? kEmpty : *it;
}

// A reference, or a probe's waveform (`probe`: its offset defaults to 0 and its amplitudes are in
// `unit`, V for a probe at the plant input).
ReferenceConfig parse_reference(const json& j, const std::string& path, bool probe = false, std::string_view unit = "um") {
  require_object(j, path);
  using T = ReferenceConfig::Type;
  ReferenceConfig r;
  const std::string type = string_field(j, path, "type", experiment_schema().references.front().type);
  const std::string tp = join_path(path, "type");
  constexpr double kPos = 1e4;  // um: far beyond any stroke, keeps arithmetic sane
  const auto& S = experiment_schema();
  // The field as declared, with a probe's offset default and unit.
  auto spec = [&](FieldSpec f) {
    if (probe && f.name == "offset") f.def = 0.0;
    if (f.unit == "um") f.unit = std::string(unit);
    return f;
  };
  if (type == "sine" || type == "triangle") {
    check_keys(j, path, {"type", "amplitude", "frequency", "offset"});
    r.type = type == "sine" ? T::kSine : T::kTriangle;
    const auto& F = ref_fields(type);
    r.amplitude = number(j, path, spec(field(F, "amplitude")));
    r.frequency = number(j, path, spec(field(F, "frequency")));
    r.offset = number(j, path, spec(field(F, "offset")));
  } else if (type == "multisine") {
    check_keys(j, path, {"type", "offset", "tones", "period"});
    r.type = T::kMultisine;
    r.offset = number(j, path, spec(field(ref_fields(type), "offset")));
    r.period = number(j, path, field(ref_fields(type), "period"));
    const json& tones = member(j, "tones");
    const std::string tpath = join_path(path, "tones");
    const std::size_t max_tones = probe ? S.max_probe_tones : S.max_tones;
    if (!tones.is_array() || tones.empty() || tones.size() > max_tones)
      throw ConfigError(tpath, "expected an array of 1 to " + std::to_string(max_tones) +
                                   " {amplitude, frequency, phase} objects");
    for (std::size_t i = 0; i < tones.size(); ++i) {
      const std::string p = tpath + "[" + std::to_string(i) + "]";
      require_object(tones[i], p);
      check_keys(tones[i], p, {"amplitude", "frequency", "phase"});
      r.tones.push_back({number(tones[i], p, spec(field(S.tone, "amplitude"))), number(tones[i], p, spec(field(S.tone, "frequency"))),
                         number(tones[i], p, spec(field(S.tone, "phase")))});
      // A declared period is a promise the analysis relies on (whole periods, no window): every
      // tone must repeat in it.
      const double cycles = r.tones.back().frequency * r.period;
      if (r.period > 0.0 && std::abs(cycles - std::round(cycles)) > 1e-6 * std::max(1.0, cycles))
        throw ConfigError(p + ".frequency", num(r.tones.back().frequency) + " Hz does not repeat in the declared period " +
                                                num(r.period) + " s (" + num(cycles) +
                                                " cycles; every tone must be a whole multiple of 1/period)");
    }
  } else if (type == "step") {
    check_keys(j, path, {"type", "initial", "final", "time"});
    r.type = T::kStep;
    const auto& F = ref_fields(type);
    r.initial = number(j, path, spec(field(F, "initial")));
    r.final_value = number(j, path, spec(field(F, "final")));
    r.time = number(j, path, spec(field(F, "time")));
  } else if (type == "chirp") {
    check_keys(j, path, {"type", "amplitude", "offset", "f0", "f1", "sweep_time"});
    r.type = T::kChirp;
    const auto& F = ref_fields(type);
    r.amplitude = number(j, path, spec(field(F, "amplitude")));
    r.offset = number(j, path, spec(field(F, "offset")));
    r.frequency = number(j, path, spec(field(F, "f0")));
    r.frequency_end = number(j, path, spec(field(F, "f1")));
    r.sweep_time = number(j, path, spec(field(F, "sweep_time")));
  } else if (type == "samples") {
    check_keys(j, path, {"type", "dt", "values"});
    r.type = T::kSamples;
    r.sample_dt = number(j, path, field(ref_fields(type), "dt"));
    const json& v = member(j, "values");
    const std::string vpath = join_path(path, "values");
    if (!v.is_array() || v.empty() || v.size() > 10'000'000)
      throw ConfigError(vpath, "expected an array of 1 to 10000000 positions (um)");
    r.values.reserve(v.size());
    for (std::size_t i = 0; i < v.size(); ++i)
      r.values.push_back(number_value(v[i], vpath + "[" + std::to_string(i) + "]", -kPos, kPos, unit));
  } else {
    std::string list;
    for (const auto& rs : S.references) list += (list.empty() ? "" : ", ") + rs.type;
    if (probe) list += ", noise";
    throw ConfigError(tp, std::string("unknown ") + (probe ? "probe signal" : "reference") + " type " +
                              show(member(j, "type")) + " (allowed: " + list + ")");
  }
  return r;
}

// "excitation": {"at": "u" | "y", "signal": {...}}: a loop probe (signal/excitation.hpp).
ExcitationConfig parse_excitation(const json& j, const std::string& path) {
  ExcitationConfig e;
  if (j.is_null() || (j.is_object() && j.empty())) return e;
  require_object(j, path);
  check_keys(j, path, {"at", "signal"});
  const std::string at = string_field(j, path, "at", "");
  if (at == "u") e.at = ExcitationConfig::At::kU;
  else if (at == "y") e.at = ExcitationConfig::At::kY;
  else throw ConfigError(join_path(path, "at"), "expected \"u\" (plant input, V) or \"y\" (plant output, um), got " +
                                               show(member(j, "at")));
  const std::string unit = at == "u" ? "V" : "um";
  const json& sig = member(j, "signal");
  const std::string sp = join_path(path, "signal");
  require_object(sig, sp);
  if (sig.empty()) throw ConfigError(sp, "required: the probe's waveform, e.g. {\"type\": \"multisine\", \"period\": 0.2, \"tones\": [...]}");
  if (string_field(sig, sp, "type", "") == "noise") {
    check_keys(sig, sp, {"type", "amplitude"});
    e.noise = true;
    FieldSpec f = field(experiment_schema().probe_noise, "amplitude");
    f.unit = unit;
    e.noise_std = number(sig, sp, f);
    return e;
  }
  e.signal = parse_reference(sig, sp, true, unit);
  return e;
}

}  // namespace

json finite_or_null(double v) { return std::isfinite(v) ? json(v) : json(nullptr); }

std::vector<double> parse_params(const json& j, ParamSchema schema, std::vector<double> base,
                                 const std::string& path) {
  if (j.is_null()) return base;
  require_object(j, path);
  for (auto it = j.begin(); it != j.end(); ++it) {
    const auto idx = find_param(schema, it.key());
    if (!idx) {
      std::string list;
      for (const auto& s : schema) list += (list.empty() ? "" : ", ") + std::string(s.name);
      throw ConfigError(join_path(path, it.key()), "unknown parameter (allowed: " + list + ")");
    }
    const ParamSpec& s = schema[*idx];
    base[*idx] = number_value(*it, join_path(path, it.key()), s.min, s.max, s.unit == "-" ? "" : s.unit);
  }
  return base;
}

ExperimentConfig parse_experiment(const json& j, const ParseLimits& limits) {
  require_object(j, "");
  check_keys(j, "", {"name", "scenario", "duration", "settle", "dt", "seed", "backend", "reference", "disturbances",
                     "controller", "metrics", "limits", "realtime", "excitation"});
  ExperimentConfig c;
  c.name = string_field(j, "", "name", "experiment");
  if (c.name.size() > 200) throw ConfigError("name", "longer than 200 characters");
  c.scenario = string_field(j, "", "scenario", "");
  if (c.scenario.size() > 100) throw ConfigError("scenario", "longer than 100 characters");
  const auto& S = experiment_schema();
  c.duration = number(j, "", field(S.general, "duration"));
  c.settle = number(j, "", field(S.general, "settle"));
  c.dt = number(j, "", field(S.general, "dt"));
  if (auto s = j.find("seed"); s != j.end() && !s->is_null()) {
    if (!s->is_number_integer() || s->get<double>() < 0 || s->get<double>() > 9007199254740991.0)
      throw ConfigError("seed", "expected an integer in [0, 9007199254740991], got " + show(*s));
    c.seed = s->get<std::uint64_t>();
  }
  if (c.duration < c.dt)
    throw ConfigError("duration", num(c.duration) + " is shorter than one sample (dt = " + num(c.dt) + " s)");

  // backend
  const json& b = member(j, "backend");
  require_object(b, "backend");
  const std::string btype = string_field(b, "backend", "type", "sim");
  if (btype == "stage") {
    // A client names a stage; where it is and what it may do come only from the admin's file.
    for (auto it = b.begin(); it != b.end(); ++it)
      if (it.key() != "type" && it.key() != "name")
        throw ConfigError("backend." + it.key(),
                          "not allowed on a stage: a stage's address, device and limits come only from the server's "
                          "stages file (allowed: type, name)");
    c.backend.type = "stage";
    c.backend.stage = string_field(b, "backend", "name", "");
    std::string list;
    for (const auto& n : limits.stages) list += (list.empty() ? "" : ", ") + n;
    if (std::find(limits.stages.begin(), limits.stages.end(), c.backend.stage) == limits.stages.end())
      throw ConfigError("backend.name", limits.stages.empty()
                                            ? std::string("this server has no stages (pealab serve --stages FILE)")
                                            : "unknown stage " + show(member(b, "name")) + " (configured: " + list + ")");
  } else {
  check_keys(b, "backend", {"type", "plant", "noise_std", "quantize", "delay_samples", "resonance"});
  c.backend.type = btype;
  if (c.backend.type != "sim")
    throw ConfigError("backend.type", "unknown backend " + show(b["type"]) + " (allowed: sim, stage)");
  {
    const auto schema = PeaStage::schema();
    auto defaults = PeaStage::default_params();
    auto v = parse_params(member(b, "plant"), schema, std::vector<double>(defaults.begin(), defaults.end()),
                          "backend.plant");
    std::copy(v.begin(), v.end(), c.backend.plant.begin());
    const auto& p = c.backend.plant;
    if (p[PeaStage::kUMax] <= p[PeaStage::kUMin])
      throw ConfigError("backend.plant.u_max", "must be greater than u_min (" + num(p[PeaStage::kUMin]) + ")");
    if (p[PeaStage::kXMax] <= p[PeaStage::kXMin])
      throw ConfigError("backend.plant.x_max", "must be greater than x_min (" + num(p[PeaStage::kXMin]) + ")");
    if (std::abs(p[PeaStage::kBwG]) > p[PeaStage::kBwB] || (p[PeaStage::kBwB] == 0.0 && p[PeaStage::kBwA] > 0.0))
      throw ConfigError("backend.plant.bw_G", "|bw_G| = " + num(std::abs(p[PeaStage::kBwG])) +
                                                  " must not exceed bw_B = " + num(p[PeaStage::kBwB]) +
                                                  ", and bw_B must be positive (a bounded hysteresis loop)");
    if (p[PeaStage::kG1] + p[PeaStage::kG2] >= 1.0)
      throw ConfigError("backend.plant.creep_g2", "creep_g1 + creep_g2 must be below 1");
    for (std::size_t i : {std::size_t{PeaStage::kDacBits}, std::size_t{PeaStage::kAdcBits}, std::size_t{PeaStage::kNsub}})
      if (p[i] != std::floor(p[i]))
        throw ConfigError("backend.plant." + std::string(schema[i].name), "must be an integer, got " + num(p[i]));
  }
  if (const int n = PeaStage::substeps(c.backend.plant, c.dt); n > 1000)
    throw ConfigError("dt", "the stage's fastest pole (" + num(PeaStage::fastest_pole(c.backend.plant)) +
                                " rad/s) needs " + num(n) + " RK4 substeps per sample of " + num(c.dt) +
                                " s; at most 1000 (lower dt, or raise backend.plant.m / creep time constants)");
  c.backend.noise_std = number(b, "backend", field(S.backend, "noise_std"));
  c.backend.quantize = bool_field(b, "backend", "quantize", true);
  c.backend.delay_samples = static_cast<int>(number(b, "backend", field(S.backend, "delay_samples")));
  {
    const json& res = member(b, "resonance");
    require_object(res, "backend.resonance");
    check_keys(res, "backend.resonance", {"freq_hz", "damping"});
    c.backend.resonance.freq_hz = number(res, "backend.resonance", field(S.resonance, "freq_hz"));
    c.backend.resonance.damping = number(res, "backend.resonance", field(S.resonance, "damping"));
  }
  }

  c.reference = parse_reference(member(j, "reference"), "reference");
  c.excitation = parse_excitation(member(j, "excitation"), "excitation");
  // A declared period must be a whole number of samples, or the periods do not line up.
  auto check_period = [&](const ReferenceConfig& r, const std::string& path) {
    if (r.type != ReferenceConfig::Type::kMultisine || r.period <= 0.0) return;
    const double n = r.period / c.dt;
    if (std::abs(n - std::round(n)) > 1e-6 * n || std::round(n) < 2.0)
      throw ConfigError(path + ".period", num(r.period) + " s is not a whole number (>= 2) of samples of dt = " +
                                              num(c.dt) + " s (" + num(n) + ")");
  };
  check_period(c.reference, "reference");
  if (c.excitation.enabled() && !c.excitation.noise) check_period(c.excitation.signal, "excitation.signal");

  // disturbances
  const json& d = member(j, "disturbances");
  if (!d.is_null() && !(d.is_object() && d.empty())) {
    if (!d.is_array()) throw ConfigError("disturbances", "expected an array, got " + show(d));
    if (d.size() > S.max_disturbances)
      throw ConfigError("disturbances", "at most " + std::to_string(S.max_disturbances) + " disturbances");
    for (std::size_t i = 0; i < d.size(); ++i) {
      const std::string p = "disturbances[" + std::to_string(i) + "]";
      require_object(d[i], p);
      check_keys(d[i], p, {"type", "time", "amplitude"});
      const std::string type = string_field(d[i], p, "type", "step");
      if (type != "step") throw ConfigError(p + ".type", "unknown disturbance " + show(d[i]["type"]) + " (allowed: step)");
      c.disturbances.push_back({DisturbanceConfig::Type::kStep, number(d[i], p, field(S.disturbance, "time")),
                                number(d[i], p, field(S.disturbance, "amplitude"))});
    }
  }

  // controller
  const json& ctl = member(j, "controller");
  require_object(ctl, "controller");
  check_keys(ctl, "controller", {"type", "params"});
  c.controller.type = string_field(ctl, "controller", "type", S.default_controller);
  const ControllerDescriptor* info = find_controller(c.controller.type);
  if (!info) {
    std::string list;
    for (const auto& ci : controller_registry()) list += (list.empty() ? "" : ", ") + std::string(ci.type);
    throw ConfigError("controller.type", "unknown controller " + show(ctl["type"]) + " (allowed: " + list + ")");
  }
  c.controller.params = parse_params(member(ctl, "params"), info->schema, default_params(*info), "controller.params");
  // The one check of the core (ranges, integers, the type's cross-field rule such as u_min < u_max).
  if (auto e = check_controller_params(*info, c.controller.params))
    throw ConfigError("controller.params" + (e->field.empty() ? "" : "." + e->field), e->message);

  // metrics window
  const json& m = member(j, "metrics");
  require_object(m, "metrics");
  check_keys(m, "metrics", {"from", "to", "periods"});
  if (const auto np = m.find("periods"); np != m.end() && !np->is_null()) {
    // The window follows the reference: its last N periods, so a sweep over frequency measures
    // whole cycles at every point (from/to, when also given, must be what N periods make).
    const double periods = number(m, "metrics", "periods", 0.0, 0.5, 1e4, "periods");
    const double period = reference_period(c.reference);
    if (period <= 0)
      throw ConfigError("metrics.periods", "the reference has no period (allowed with sine, triangle and multisine)");
    const double span = periods * period;
    if (span > c.duration * (1 + 1e-12))  // the settle holds the reference: no period there
      throw ConfigError("metrics.periods", num(periods) + " periods of " + num(1.0 / period) + " Hz are " + num(span) +
                                               " s, longer than the duration (" + num(c.duration) + " s); allowed [0.5, " +
                                               num(c.duration / period) + "] here");
    const double from = c.duration - span, tol = 1e-9 * std::max(1.0, c.duration);
    for (const char* k : {"from", "to"})
      if (const auto v = m.find(k); v != m.end() && !v->is_null() &&
          (!v->is_number() || std::abs(v->get<double>() - (k[0] == 'f' ? from : c.duration)) > tol))
        throw ConfigError(std::string("metrics.") + k, "set by metrics.periods (" + num(k[0] == 'f' ? from : c.duration) +
                                                          " s here): give periods or from/to, not both");
    c.metrics.from = from;
    c.metrics.to = c.duration;
  } else {
    // Bounded by the run itself: [-settle, duration] for from, [from, 1e5] for to.
    c.metrics.from = number(m, "metrics", "from", field(S.metrics, "from").def, -c.settle, c.duration, "s");
    c.metrics.to = number(m, "metrics", "to", c.duration, c.metrics.from, 1e5, "s");
  }
  // The window must hold at least one sample: [from, to) with from < to and from < duration.
  if (c.metrics.to <= c.metrics.from || c.metrics.from >= c.duration)
    throw ConfigError(c.metrics.from >= c.duration ? "metrics.from" : "metrics.to",
                      "the window [" + num(c.metrics.from) + ", " + num(c.metrics.to) + ") s holds no sample of the run [" +
                          num(-c.settle) + ", " + num(c.duration) + ") s");

  const json& l = member(j, "limits");
  require_object(l, "limits");
  check_keys(l, "limits", {"max_abs_u_cmd", "max_abs_x"});
  c.limits.max_abs_u_cmd = number(l, "limits", field(S.limits, "max_abs_u_cmd"));
  c.limits.max_abs_x = number(l, "limits", field(S.limits, "max_abs_x"));

  const bool stage = c.backend.type == "stage";
  if (stage && !c.disturbances.empty())
    throw ConfigError("disturbances", "a real stage cannot take an injected disturbance (allowed on the simulated stage only)");
  const json& rt = member(j, "realtime");
  require_object(rt, "realtime");
  if (!rt.empty() && !stage)
    throw ConfigError("realtime", "only runs on a stage (backend.type \"stage\") run on the real-time loop");
  check_keys(rt, "realtime", {"max_consecutive_overruns"});
  if (auto n = rt.find("max_consecutive_overruns"); n != rt.end() && !n->is_null()) {
    if (!n->is_number_integer() || n->get<double>() < 0 || n->get<double>() > 1e6)
      throw ConfigError("realtime.max_consecutive_overruns",
                        "expected an integer in [0, 1000000] (0 = count overruns and go on), got " + show(*n));
    c.realtime.max_consecutive_overruns = n->get<int>();
  }

  // Bound the memory a run may ask for: samples x channels x 8 bytes.
  const double samples = std::round(c.settle / c.dt) + std::round(c.duration / c.dt);
  const double values = samples * static_cast<double>(Experiment::kFixedChannels + info->signals.size() +
                                                      (c.excitation.enabled() ? 1 : 0));
  if (values > limits.max_values)
    throw ConfigError("duration", "(settle + duration)/dt = " + num(samples) + " samples x " +
                                      num(values / samples) + " channels exceeds the limit of " +
                                      num(limits.max_values) + " values; shorten the run or raise dt");
  // Bound the CPU time a run may ask for: samples x RK4 substeps per sample.
  const int substeps = PeaStage::substeps(c.backend.plant, c.dt);
  if (samples * substeps > limits.max_work)
    throw ConfigError(substeps > 1 ? "dt" : "duration",
                      "(settle + duration)/dt = " + num(samples) + " samples x " + num(substeps) +
                          " RK4 substeps per sample (backend.plant at dt = " + num(c.dt) + " s) = " +
                          num(samples * substeps) + " substeps exceeds the limit of " + num(limits.max_work) +
                          "; shorten the run, or choose dt and backend.plant needing fewer substeps");
  return c;
}

ExperimentConfig parse_experiment_text(const std::string& text, const ParseLimits& limits) {
  json j;
  try {
    j = parse_body(text);  // names the field where the syntax broke; bounded nesting
  } catch (const json::exception& e) {  // number overflow (1e999)
    throw ConfigError("", std::string("invalid JSON: ") + e.what());
  }
  return parse_experiment(j, limits);
}

namespace {
json reference_json(const ReferenceConfig& r) {
  using T = ReferenceConfig::Type;
  switch (r.type) {
    case T::kSine: return {{"type", "sine"}, {"amplitude", r.amplitude}, {"frequency", r.frequency}, {"offset", r.offset}};
    case T::kTriangle: return {{"type", "triangle"}, {"amplitude", r.amplitude}, {"frequency", r.frequency}, {"offset", r.offset}};
    case T::kMultisine: {
      json tones = json::array();
      for (const auto& t : r.tones) {
        json o = {{"amplitude", t.amplitude}, {"frequency", t.frequency}};
        if (t.phase != 0.0) o["phase"] = t.phase;
        tones.push_back(std::move(o));
      }
      return {{"type", "multisine"}, {"offset", r.offset}, {"tones", tones}, {"period", r.period}};
    }
    case T::kStep: return {{"type", "step"}, {"initial", r.initial}, {"final", r.final_value}, {"time", r.time}};
    case T::kChirp:
      return {{"type", "chirp"}, {"amplitude", r.amplitude}, {"offset", r.offset}, {"f0", r.frequency},
              {"f1", r.frequency_end}, {"sweep_time", r.sweep_time}};
    case T::kSamples: return {{"type", "samples"}, {"dt", r.sample_dt}, {"values", r.values}};
  }
  return {};
}
}  // namespace

json backend_json(const BackendConfig& b) {
  json plant = json::object();
  const auto schema = PeaStage::schema();
  for (std::size_t i = 0; i < schema.size(); ++i) plant[std::string(schema[i].name)] = b.plant[i];
  return {{"type", b.type},
          {"plant", plant},
          {"noise_std", b.noise_std},
          {"quantize", b.quantize},
          {"delay_samples", b.delay_samples},
          {"resonance", {{"freq_hz", b.resonance.freq_hz}, {"damping", b.resonance.damping}}}};
}

json to_json(const ExperimentConfig& c) {
  json params = json::object();
  if (const ControllerDescriptor* info = find_controller(c.controller.type)) {
    const auto values = c.controller.params.empty() ? default_params(*info) : c.controller.params;
    for (std::size_t i = 0; i < info->schema.size(); ++i) params[std::string(info->schema[i].name)] = values[i];
  }
  json dist = json::array();
  for (const auto& d : c.disturbances) dist.push_back({{"type", "step"}, {"time", d.time}, {"amplitude", d.amplitude}});
  json metrics = {{"from", c.metrics.from}};
  metrics["to"] = std::isfinite(c.metrics.to) ? c.metrics.to : c.duration;
  json out = {{"name", c.name},
          {"scenario", c.scenario},
          {"duration", c.duration},
          {"settle", c.settle},
          {"dt", c.dt},
          {"seed", c.seed},
          {"backend", c.backend.type == "stage"
                          ? json{{"type", "stage"}, {"name", c.backend.stage}}
                          : backend_json(c.backend)},
          {"reference", reference_json(c.reference)},
          {"disturbances", dist},
          {"controller", {{"type", c.controller.type}, {"params", params}}},
          {"metrics", metrics},
          {"limits", {{"max_abs_u_cmd", c.limits.max_abs_u_cmd}, {"max_abs_x", c.limits.max_abs_x}}}};
  if (c.backend.type == "stage") out["realtime"] = {{"max_consecutive_overruns", c.realtime.max_consecutive_overruns}};
  if (c.excitation.enabled())
    out["excitation"] = {{"at", to_string(c.excitation.at)},
                         {"signal", c.excitation.noise ? json{{"type", "noise"}, {"amplitude", c.excitation.noise_std}}
                                                       : reference_json(c.excitation.signal)}};
  return out;
}

json to_json(const Metrics& m) {
  // The run-wide figures (after the settle) exist even when the window has no sample.
  json o = {{"e_max_run", finite_or_null(m.e_max_run)}, {"e_rms_transient", finite_or_null(m.e_rms_transient)}};
  if (m.samples == 0) {  // no sample in the window (e.g. diverged before it): no figures, not zeros
    for (const char* k : {"e_rl", "e_rms", "e_max", "u_rms", "du_max", "stroke", "e_rms_true", "e_max_true", "e_rl_true",
                          "settling_time"})
      o[k] = nullptr;
    o["samples"] = 0;
    return o;
  }
  o.update({{"e_rl", finite_or_null(m.e_rl)}, {"e_rms", finite_or_null(m.e_rms)}, {"e_max", finite_or_null(m.e_max)},
            {"u_rms", finite_or_null(m.u_rms)}, {"du_max", finite_or_null(m.du_max)}, {"stroke", finite_or_null(m.stroke)},
            {"e_rms_true", finite_or_null(m.e_rms_true)}, {"e_max_true", finite_or_null(m.e_max_true)},
            {"e_rl_true", finite_or_null(m.e_rl_true)}, {"settling_time", finite_or_null(m.settling_time)},
            {"samples", m.samples}});
  return o;
}

json to_json(std::span<const SignalSpec> signals) {
  json a = json::array();
  for (const auto& s : signals) {
    json o = {{"name", s.name}, {"unit", s.unit}, {"group", s.group}, {"help", s.help}};
    if (s.right_axis) o["axis"] = "right";
    a.push_back(std::move(o));
  }
  return a;
}

json to_json(ParamSchema schema) {
  json a = json::array();
  for (const auto& s : schema)
    a.push_back({{"name", s.name}, {"unit", s.unit}, {"default", s.default_value}, {"min", s.min}, {"max", s.max}, {"help", s.help},
                 {"integer", s.integer}});
  return a;
}

}  // namespace pealab::json

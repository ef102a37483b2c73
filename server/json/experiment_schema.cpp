#include "json/experiment_schema.hpp"

#include <stdexcept>

#include "control/controller.hpp"
#include "db/run_store.hpp"
#include "experiment/experiment_config.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/paper_suite.hpp"
#include "experiment/stage_variants.hpp"

#include <cmath>
#include "json/experiment_json.hpp"
#include "plant/pea_stage.hpp"

namespace pealab::json {

namespace {
constexpr double kPos = 1e4;  // um: far beyond any stroke, keeps arithmetic sane

ExperimentSchema build() {
  const ExperimentConfig e{};
  const ReferenceConfig r{};
  const DisturbanceConfig d{};
  const DivergenceLimits l{};
  const BackendConfig b{};
  ExperimentSchema s;
  s.general = {
      {"duration", "Duration", "s", e.duration, 0.0, 1e5, "Run time after t = 0."},
      {"settle", "Settle", "s", e.settle, 0.0, 1e5,
       "Hold before t = 0: the reference holds its t = 0 value while the controller runs."},
      {"dt", "Sample period dt", "s", e.dt, 1e-6, 0.1, "Control and sample period (0.0002 s = 5 kHz, the paper's)."},
      {"seed", "Seed", "", static_cast<double>(e.seed), 0.0, 9007199254740991.0,
       "Seeds the sensor noise: same seed, same trace.", true},
  };
  const FieldSpec amp{"amplitude", "Amplitude", "um", r.amplitude, 0.0, kPos, "Half the peak-to-peak range."};
  const FieldSpec off{"offset", "Offset", "um", r.offset, -kPos, kPos, "Centre of the motion."};
  const FieldSpec freq{"frequency", "Frequency", "Hz", r.frequency, 1e-4, 1e4, ""};
  s.references = {
      {"sine", "Sine", "xd = offset − amplitude·cos(2π f t): starts at rest at its lowest point.", {amp, freq, off}},
      {"triangle", "Triangle", "Constant-speed sweeps between offset ± amplitude.", {amp, freq, off}},
      {"multisine", "Multisine", "Sum of tones about an offset (the paper's hybrid 2 + 5 Hz).",
       {{"offset", "Offset", "um", 5.5, -kPos, kPos, "Centre of the motion (5.5 um in the hybrid test)."},
        {"period", "Period", "s", r.period, 0.0, 1e4,
         "Declares the signal periodic (0: not declared): every tone a whole multiple of 1/period, the period a whole "
         "number of samples. Its frequency response is then taken over whole periods without a window."}}},
      {"step", "Step", "From initial to final at the given time.",
       {{"initial", "Initial", "um", r.initial, -kPos, kPos, ""},
        {"final", "Final", "um", r.final_value, -kPos, kPos, ""},
        {"time", "Step time", "s", r.time, 0.0, 1e6, ""}}},
      {"chirp", "Chirp", "Sine sweep from f0 to f1 over sweep_time.",
       {amp, off,
        {"f0", "f0", "Hz", r.frequency, 0.0, 1e4, "Start frequency."},
        {"f1", "f1", "Hz", r.frequency_end, 0.0, 1e4, "End frequency."},
        {"sweep_time", "Sweep time", "s", r.sweep_time, 1e-3, 1e6, ""}}},
      {"samples", "Samples", "Positions (um) every dt seconds, held between samples.",
       {{"dt", "Sample spacing", "s", r.sample_dt, 1e-6, 1e3, ""}}},
  };
  s.tone = {{"amplitude", "Amplitude", "um", 0.0, 0.0, kPos, ""},
            {"frequency", "Frequency", "Hz", 1.0, 1e-4, 1e4, ""},
            {"phase", "Phase", "rad", 0.0, -1e3, 1e3, "amplitude cos(2π f t + phase) (0: the tone starts at its lowest point)"}};
  s.probe_noise = {{"amplitude", "Noise σ", "um", 0.0, 0.0, 1e3, "White Gaussian noise of this standard deviation per sample"}};
  s.probe_points = {"u", "y"};
  s.disturbance = {{"time", "Step at", "s", d.time, -1e5, 1e5, ""},
                   {"amplitude", "Amplitude", "um", d.amplitude, -1e3, 1e3, "Equivalent static displacement at the input."}};
  s.metrics = {{"from", "Metrics from", "s", MetricsWindow{}.from, -1e5, 1e5,
                "Start of the window of e_RL, e_rms, e_max (steady state); within [−settle, duration)."},
               {"to", "Metrics to", "s", e.duration, -1e5, 1e5,
                "End of the window (default: the end of the run); after metrics.from."}};
  s.limits = {{"max_abs_u_cmd", "Max |u command|", "V", l.max_abs_u_cmd, 1e-3, 1e12, "Beyond this the run ends as diverged."},
              {"max_abs_x", "Max |x|", "um", l.max_abs_x, 1e-3, 1e12, "Beyond this the run ends as diverged."}};
  s.backend = {{"noise_std", "Sensor noise σ", "um", b.noise_std, 0.0, 100.0, "White Gaussian noise on x before the ADC."},
               {"delay_samples", "Command delay", "samples", static_cast<double>(b.delay_samples), 0.0, 1000.0,
                "Transport delay: the command of sample k reaches the stage at sample k + n (0 = none).", true}};
  s.resonance = {{"freq_hz", "Structural mode f_n", "Hz", b.resonance.freq_hz, 0.0, 1e5,
                  "A series mode between actuator and measured platform, wn²/(s² + 2ζ wn s + wn²); 0 = off."},
                 {"damping", "Structural mode ζ", "", b.resonance.damping, 1e-4, 10.0,
                  "Damping ratio of the structural mode (peak 1/(2ζ))."}};
  s.default_controller = ControllerConfig{}.type;
  return s;
}

nlohmann::json fields_json(const std::vector<FieldSpec>& fs) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& f : fs)
    a.push_back({{"name", f.name}, {"label", f.label}, {"unit", f.unit}, {"default", f.def}, {"min", f.min},
                 {"max", f.max}, {"help", f.help}, {"integer", f.integer}});
  return a;
}

nlohmann::json number_schema(const FieldSpec& f) {
  nlohmann::json o = {{"type", f.integer ? "integer" : "number"}, {"minimum", f.min}, {"maximum", f.max},
                      {"default", f.def}};
  std::string d = f.label;
  if (!f.unit.empty()) d += " (" + f.unit + ")";
  if (!f.help.empty()) d += ". " + f.help;
  o["description"] = d;
  return o;
}

nlohmann::json object_schema(const std::vector<FieldSpec>& fs) {
  nlohmann::json props = nlohmann::json::object();
  for (const auto& f : fs) props[f.name] = number_schema(f);
  return {{"type", "object"}, {"additionalProperties", false}, {"properties", props}};
}
}  // namespace

const ExperimentSchema& experiment_schema() {
  static const ExperimentSchema s = build();
  return s;
}

const FieldSpec& field(const std::vector<FieldSpec>& fields, std::string_view name) {
  for (const auto& f : fields)
    if (f.name == name) return f;
  throw std::logic_error("no experiment field '" + std::string(name) + "'");
}

const ReferenceSpec* reference_spec(std::string_view type) {
  for (const auto& r : experiment_schema().references)
    if (r.type == type) return &r;
  return nullptr;
}

nlohmann::json schema_json() {
  const auto& s = experiment_schema();
  nlohmann::json refs = nlohmann::json::array();
  for (const auto& r : s.references)
    refs.push_back({{"type", r.type}, {"label", r.label}, {"help", r.help}, {"fields", fields_json(r.fields)},
                    {"form", r.type != "samples"}});  // samples need a stored array: not typed in a form
  // What the form suggests for a new tone list or input step: the paper's hybrid test.
  nlohmann::json suggested = {{"tones", nlohmann::json::array()},
                              {"disturbance", {{"type", "step"}, {"time", 2.5}, {"amplitude", 1.0}}}};
  for (const auto& sc : paper_scenarios())
    if (sc.config.reference.type == ReferenceConfig::Type::kMultisine) {
      for (const auto& t : sc.config.reference.tones)
        suggested["tones"].push_back({{"amplitude", t.amplitude}, {"frequency", t.frequency}});
      if (!sc.config.disturbances.empty())
        suggested["disturbance"] = {{"type", "step"}, {"time", sc.config.disturbances[0].time},
                                    {"amplitude", sc.config.disturbances[0].amplitude}};
    }
  nlohmann::json groups = nlohmann::json::array();
  for (const auto& g : chart_groups())
    groups.push_back({{"key", g.key}, {"title", g.title}, {"subtitle", g.subtitle}, {"unit", g.unit}});
  // The paper's Table 2 as printed (core/experiment/paper_suite.cpp), for the dashboard's
  // "paper" figures: {metric: {scenario: {controller: value}}} and its rows in order.
  nlohmann::json table2 = {{"e_rl", nlohmann::json::object()}, {"e_rms", nlohmann::json::object()},
                           {"e_max", nlohmann::json::object()}};
  // Rows: [metric, unit, scenario, window id, window label] (paper_suite's suite_windows()); the
  // hybrid e_max has two: the whole run and after the step (the paper's reading).
  nlohmann::json rows = nlohmann::json::array();
  // The true error (x_true - xd) beside each measured e_rms and e_max row.
  for (auto id : suite_sine_ids()) rows.push_back({"e_rl", "%", std::string(id), suite_windows(id).front().id, suite_windows(id).front().label});
  for (auto id : suite_sine_ids()) {
    const auto w = suite_windows(id).front();
    rows.push_back({"e_rms", "um", std::string(id), w.id, w.label});
    rows.push_back({"e_rms_true", "um", std::string(id), w.id, w.label});
  }
  for (const auto& w : suite_windows(kHybridId)) {
    rows.push_back({"e_max", "um", std::string(kHybridId), w.id, w.label});
    rows.push_back({"e_max_true", "um", std::string(kHybridId), w.id, w.label});
  }
  for (const auto& sc : paper_scenarios())
    for (const auto& c : controller_registry())
      if (auto p = paper_table2(c.type, sc.id)) {
        const std::string type(c.type);
        if (std::isfinite(p->e_rl)) table2["e_rl"][sc.id][type] = p->e_rl;
        if (std::isfinite(p->e_rms)) table2["e_rms"][sc.id][type] = p->e_rms;
        if (std::isfinite(p->e_max)) table2["e_max"][sc.id][type] = p->e_max;
      }
  // The suite's gain sets (core/experiment/paper_suite: one list), for the suite view's choice.
  nlohmann::json gains = nlohmann::json::array();
  for (const auto& g : gain_sets())
    gains.push_back({{"id", g.id}, {"stage", g.stage}, {"title", g.title}});
  return {
      {"general", fields_json(s.general)},
      {"references", refs},
      {"tone", fields_json(s.tone)},
      {"max_tones", s.max_tones},
      {"disturbance", fields_json(s.disturbance)},
      {"max_disturbances", s.max_disturbances},
      {"metrics", fields_json(s.metrics)},
      {"limits", fields_json(s.limits)},
      {"backend", fields_json(s.backend)},
      {"resonance", fields_json(s.resonance)},
      {"excitation", {{"at", s.probe_points}, {"noise", fields_json(s.probe_noise)}, {"max_tones", s.max_probe_tones}}},
      {"default_controller", s.default_controller},
      {"suggested", suggested},
      {"default_experiment", to_json(parse_experiment(nlohmann::json::object()))},
      {"channels", to_json(fixed_channels())},
      {"chart_groups", groups},
      {"statuses", std::vector<std::string>(db::kRunStatuses.begin(), db::kRunStatuses.end())},
      {"finished_statuses", std::vector<std::string>(db::kRunStatuses.begin() + 2, db::kRunStatuses.end())},
      {"active_statuses", std::vector<std::string>(db::kRunStatuses.begin(), db::kRunStatuses.begin() + 2)},
      // The statuses of a run that went wrong (the dashboard marks them): it did not end by
      // itself with a result, nor was it stopped by someone.
      {"bad_statuses", {"diverged", "failed", "interrupted", "faulted"}},
      {"metric_names",
       {{{"name", "e_rl"}, {"label", "e_RL"}, {"unit", "%"}, {"help", "relative tracking error, eq. (51)"}},
        {{"name", "e_rms"}, {"label", "e_rms"}, {"unit", "µm"}, {"help", "RMS tracking error"}},
        {{"name", "e_max"}, {"label", "e_max"}, {"unit", "µm"}, {"help", "largest |e|"}},
        {{"name", "u_rms"}, {"label", "u_rms"}, {"unit", "V"}, {"help", "RMS input"}},
        {{"name", "du_max"}, {"label", "Δu_max"}, {"unit", "V"}, {"help", "largest input jump between samples"}},
        {{"name", "stroke"}, {"label", "stroke"}, {"unit", "µm"}, {"help", "max x - min x"}},
        {{"name", "e_rms_true"}, {"label", "e_rms true"}, {"unit", "µm"}, {"help", "RMS of x_true - xd over the same window (no sensor noise or ADC step in it; simulation only)"}},
        {{"name", "e_max_true"}, {"label", "e_max true"}, {"unit", "µm"}, {"help", "largest |x_true - xd| over the same window"}},
        {{"name", "e_rl_true"}, {"label", "e_RL true"}, {"unit", "%"}, {"help", "100 e_max_true / A"}},
        {{"name", "e_max_run"}, {"label", "e_max whole run"}, {"unit", "µm"}, {"help", "largest |e| over the whole run after the settle"}},
        {{"name", "e_rms_transient"}, {"label", "e_rms 0-0.2 s"}, {"unit", "µm"}, {"help", "RMS of e over the first 0.2 s after the settle (the start-up)"}},
        {{"name", "settling_time"}, {"label", "settled after"}, {"unit", "s"}, {"help", "time after which |e| stays within 2 x the window's e_max for the rest of the run"}},
        {{"name", "samples"}, {"label", "samples"}, {"unit", ""}, {"help", "samples in the metrics window"}}}},
      {"paper_table2", table2},
      {"table2_rows", rows},
      {"gain_sets", gains},
  };
}

nlohmann::json stage_variants_json() {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& v : stage_variants()) {
    BackendConfig b;
    apply_stage_variant(b, v.id);
    a.push_back({{"id", std::string(v.id)}, {"summary", std::string(v.summary)}, {"backend", backend_json(b)}});
  }
  return a;
}

namespace {
// A variant of a oneOf told apart by its `type`: required in every variant but the default one,
// so a body that omits it matches the default variant only.
nlohmann::json typed_variant(nlohmann::json o, const std::string& type, bool is_default) {
  o["properties"]["type"] = {{"type", "string"}, {"enum", {type}}};
  if (is_default)
    o["properties"]["type"]["default"] = type;
  else
    o["required"] = {"type"};
  return o;
}

nlohmann::json param_schema(const ParamSpec& p) {
  // A whole-number parameter is a number with no fraction: the server takes 3 and 3.0 alike, and
  // writes the stored config's values as numbers.
  nlohmann::json o = {{"type", "number"}, {"minimum", p.min}, {"maximum", p.max}, {"default", p.default_value}};
  if (p.integer) o["multipleOf"] = 1;
  std::string d(p.help);
  if (!p.unit.empty()) d += (d.empty() ? "" : " ") + std::string("(") + std::string(p.unit) + ")";
  if (!d.empty()) o["description"] = d;
  return o;
}
}  // namespace

nlohmann::json experiment_openapi_schema(bool submission) {
  const auto& s = experiment_schema();
  nlohmann::json props = nlohmann::json::object();
  props["name"] = {{"type", "string"}, {"maxLength", 200}, {"default", "experiment"}};
  props["scenario"] = {{"type", "string"}, {"maxLength", 100}, {"default", ""}};
  for (const auto& f : s.general) props[f.name] = number_schema(f);
  nlohmann::json one_of = nlohmann::json::array();
  for (const auto& r : s.references) {
    auto o = typed_variant(object_schema(r.fields), r.type, &r == &s.references.front());
    if (r.type == "multisine")
      o["properties"]["tones"] = {{"type", "array"}, {"minItems", 1}, {"maxItems", s.max_tones}, {"items", object_schema(s.tone)}};
    if (r.type == "samples")
      o["properties"]["values"] = {{"type", "array"}, {"minItems", 1}, {"maxItems", 10000000}, {"items", {{"type", "number"}}}};
    o["description"] = r.label + ": " + r.help;
    one_of.push_back(o);
  }
  props["reference"] = {{"oneOf", one_of}, {"description", "default type: " + s.references.front().type}};
  auto dist = object_schema(s.disturbance);
  dist["properties"]["type"] = {{"type", "string"}, {"enum", {"step"}}};
  props["disturbances"] = {{"type", "array"}, {"maxItems", s.max_disturbances}, {"items", dist}};

  // The backend: the simulated stage (the default) or a stage of the server's stages file.
  auto sim = typed_variant(object_schema(s.backend), "sim", true);
  sim["properties"]["quantize"] = {{"type", "boolean"}, {"default", true}};
  sim["properties"]["plant"] = {{"type", "object"}, {"description", "plant parameters, see GET /api/plant"}};
  sim["properties"]["resonance"] = object_schema(s.resonance);
  sim["properties"]["resonance"]["description"] =
      "Unmodelled structural mode (off while freq_hz is 0); GET /api/plant lists the stage variants that set it.";
  sim["description"] = "the simulated stage";
  nlohmann::json stage = {{"type", "object"}, {"additionalProperties", false}, {"properties", nlohmann::json::object()}};
  stage = typed_variant(stage, "stage", false);
  stage["properties"]["name"] = {{"type", "string"}, {"minLength", 1}, {"description", "a stage the admin configured (GET /api/stages)"}};
  stage["required"] = {"type", "name"};
  stage["description"] = "a real stage of the server's stages file; its run is always paced in real time";
  props["backend"] = {{"oneOf", {sim, stage}}};
  props["realtime"] = {
      {"type", "object"},
      {"additionalProperties", false},
      {"description", "the real-time loop's settings; only with backend.type \"stage\""},
      {"properties",
       {{"max_consecutive_overruns",
         {{"type", "integer"}, {"minimum", 0}, {"maximum", 1000000},
          {"description", "overruns in a row that stop the run (0 = count overruns and go on)"}}}}}};

  // The controller: one variant per registered type (plugins included), its params typed.
  nlohmann::json controllers = nlohmann::json::array();
  for (const auto& c : controller_registry()) {
    nlohmann::json params = nlohmann::json::object();
    for (const auto& p : c.schema) params[std::string(p.name)] = param_schema(p);
    nlohmann::json v = {{"type", "object"},
                        {"additionalProperties", false},
                        {"description", std::string(c.label) + ": " + std::string(c.description)},
                        {"properties",
                         {{"params", {{"type", "object"}, {"additionalProperties", false}, {"properties", params}}}}}};
    if (submission)
      v["properties"]["preset"] = {{"type", "string"},
                                   {"description", "start from this gain preset (GET /api/gain-presets; 'paper' "
                                                   "and 'tuned' are built in); params given override it"}};
    controllers.push_back(typed_variant(v, std::string(c.type), c.type == s.default_controller));
  }
  props["controller"] = {{"oneOf", controllers}};
  {
    // The loop probe: a reference waveform (offset 0 by default; V at u, um at y) or white noise.
    auto noise = object_schema(s.probe_noise);
    noise["properties"]["type"] = {{"type", "string"}, {"enum", {"noise"}}};
    nlohmann::json signals = one_of;
    for (auto& o : signals)
      if (o["properties"].contains("tones")) o["properties"]["tones"]["maxItems"] = s.max_probe_tones;
    signals.push_back(noise);
    props["excitation"] = {
        {"type", "object"},
        {"additionalProperties", false},
        {"description",
         "A loop probe (none by default), recorded as channel exc: at u (plant input, V, added to the command) or y "
         "(plant output, um, added to the measurement the controller sees). GET /api/runs/{id}/loop analyses it."},
        {"properties",
         {{"at", {{"type", "string"}, {"enum", s.probe_points}}}, {"signal", {{"oneOf", signals}}}}},
        {"required", {"at", "signal"}}};
  }
  props["metrics"] = object_schema(s.metrics);
  props["limits"] = object_schema(s.limits);
  if (submission)
    props["pace"] = {{"type", "string"},
                     {"enum", {"fast", "realtime"}},
                     {"default", "fast"},
                     {"description", "fast: as fast as the machine runs; realtime: sample by sample on the wall clock "
                                     "(a stage run is always realtime)"}};
  return {{"type", "object"},
          {"additionalProperties", false},
          {"description", submission ? "An experiment to run: the experiment, how it is paced, and a gain preset to "
                                       "start from (generated from the server's field table)."
                                     : "An experiment (generated from the server's field table; GET /api/schema serves "
                                       "the same)."},
          {"properties", props}};
}

}  // namespace pealab::json

#include "api/frequency_answers.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "experiment/probe.hpp"
#include "experiment/run_diagnostics.hpp"
#include "json/loop_json.hpp"
#include "signal/frf.hpp"

namespace pealab::api {

using Json = nlohmann::json;

namespace {

std::pair<std::size_t, std::size_t> window(std::span<const double> t, double from, double to) {
  std::size_t a = 0;
  while (a < t.size() && t[a] < from) ++a;
  std::size_t b = a;
  while (b < t.size() && t[b] < to) ++b;
  return {a, b};
}

// The rail warning over the analysed samples [a, b) (the plant's DAC range from the config).
void add_rail_check(Json& out, const std::optional<ExperimentConfig>& cfg, const ResponseColumns& c, std::size_t a,
                    std::size_t b) {
  out["warnings"] = Json::array();
  out["dac_rail_fraction"] = nullptr;
  if (!cfg || c.u.size() < b || b <= a) return;
  const auto sub = [&](std::span<const double> s) { return s.subspan(a, b - a); };
  const auto d = diagnose_run(sub(c.t), sub(c.u), sub(c.output), cfg->backend.plant, -INFINITY, INFINITY);
  out["warnings"] = json::response_warnings(d);
  out["dac_rail_fraction"] = d.dac_rail_fraction;
}

std::string num(double v) {
  char b[32];
  std::snprintf(b, sizeof b, "%g", v);
  return b;
}

}  // namespace

Json frf_answer(const std::optional<ExperimentConfig>& cfg, const std::string& input, double fs,
                const ResponseColumns& c, const ResponseQuery& q) {
  // The declared period: the probe's for its own channel, the reference's for any other pair.
  std::size_t period = 0;
  if (cfg) {
    const double dt = 1.0 / fs;
    if (input == "exc") period = static_cast<std::size_t>(cfg->excitation.period_samples(dt));
    else if (cfg->reference.type == ReferenceConfig::Type::kMultisine && cfg->reference.period > 0.0)
      period = static_cast<std::size_t>(std::llround(cfg->reference.period / dt));
  }
  if (q.method == "welch") period = 0;
  if (q.method == "periodic" && period == 0)
    throw BadQuery("method", "method=periodic: this run declares no period for input '" + input +
                                 "' (a multisine reference or probe with \"period\")");
  const auto [a, b] = window(c.t, q.from, q.to);
  const auto sub = [&](std::span<const double> s) { return s.subspan(a, b - a); };
  // A swept input's automatic segment follows its sweep rate (each bin averaged, not one segment).
  std::size_t segment = q.segment;
  if (segment == 0 && period == 0 && cfg && b > a) {
    const bool probe = input == "exc" && !cfg->excitation.noise;
    segment = sweep_segment(fs, sweep_rate(probe ? cfg->excitation.signal : cfg->reference), b - a);
  }
  FrequencyResponse r;
  try {
    r = period > 0 ? estimate_periodic(sub(c.input), sub(c.output), fs, period, q.f_max)
                   : estimate_frf(sub(c.input), sub(c.output), fs, segment, q.f_max);
  } catch (const std::invalid_argument& e) {
    throw BadQuery(period > 0 ? "from" : "segment",
                   std::string(e.what()) + " (" + std::to_string(b - a) + " samples in [" + num(q.from) + ", " +
                       num(q.to) + ") s)");
  }
  Json out = json::to_json(r);
  out["fs"] = fs;
  out["method"] = r.method;
  out["segment"] = r.segment;
  const double t0 = b > a ? c.t[a] : q.from;
  out["window"] = {{"from", t0}, {"to", t0 + static_cast<double>(r.used) / fs}, {"samples", r.used},
                   {"periods", period > 0 ? r.used / period : 0}};
  add_rail_check(out, cfg, c, a, a + r.used);
  return out;
}

Json loop_answer(const ExperimentConfig& cfg, const ResponseColumns& c, const ResponseQuery& q) {
  if (!cfg.excitation.enabled())
    throw BadQuery("", "the run has no probe: add \"excitation\": {\"at\": \"u\", \"signal\": {...}} to the experiment");
  if (q.method == "periodic" && cfg.excitation.period_samples(cfg.dt) == 0)
    throw BadQuery("method", "method=periodic: the run's probe declares no period");
  ExperimentConfig use = cfg;
  if (q.method == "welch") use.excitation.signal.period = 0.0;
  ProbeAnalysis a;
  try {
    a = analyse_probe(use, c.t, c.input, c.u, c.output, q.from, q.to, q.segment, q.f_max);
  } catch (const std::invalid_argument& e) {
    throw BadQuery(use.excitation.period_samples(cfg.dt) > 0 ? "from" : "segment", e.what());
  }
  Json out = json::to_json(a.loop);
  out["window"] = json::to_json(a.window);
  out["method"] = a.loop.s.method;
  out["fs"] = 1.0 / cfg.dt;
  const std::size_t i0 = window(c.t, a.window.from, INFINITY).first;
  add_rail_check(out, cfg, c, i0, i0 + a.window.samples);
  return out;
}

}  // namespace pealab::api

#include "json/loop_json.hpp"

#include <cstdio>

#include "json/experiment_json.hpp"

namespace pealab::json {

namespace {
nlohmann::json numbers(const std::vector<double>& v) {
  nlohmann::json a = nlohmann::json::array();
  for (double x : v) a.push_back(finite_or_null(x));
  return a;
}
}  // namespace

nlohmann::json to_json(const FrequencyResponse& r) {
  nlohmann::json valid = nlohmann::json::array();
  for (bool b : r.valid) valid.push_back(b);
  return {{"f", numbers(r.f)},
          {"mag_db", numbers(r.mag_db)},
          {"phase_deg", numbers(r.phase_deg)},
          {"coherence", numbers(r.coherence)},
          {"valid", valid},
          {"averages", r.averages},
          {"input_psd", numbers(r.input_psd)}};
}

nlohmann::json to_json(const LoopMargins& m) {
  return {{"gm_db", finite_or_null(m.gm_db)},       {"pm_deg", finite_or_null(m.pm_deg)},
          {"ms_db", finite_or_null(m.ms_db)},       {"mt_db", finite_or_null(m.mt_db)},
          {"f_crossover", finite_or_null(m.f_crossover)}, {"f_ms", finite_or_null(m.f_ms)},
          {"f_gm", finite_or_null(m.f_gm)}};
}

nlohmann::json to_json(const LoopResponse& l) {
  nlohmann::json o = {{"at", to_string(l.at)}, {"S", to_json(l.s)}, {"T", to_json(l.t)}, {"margins", to_json(l.margins)}};
  o[l.third_name] = to_json(l.third);
  return o;
}

nlohmann::json to_json(const ProbeWindow& w) {
  return {{"from", w.from}, {"to", w.to}, {"samples", w.samples}, {"periods", w.periods}};
}

nlohmann::json response_warnings(const RunDiagnostics& d) {
  nlohmann::json a = nlohmann::json::array();
  if (d.dac_rail_fraction > DiagnosticLimits{}.rail_warn) {
    char buf[240];
    std::snprintf(buf, sizeof buf,
                  "%.1f %% of the analysed samples sit at a DAC rail: the stage did not get the command there, so "
                  "this is not the response of the linear loop",
                  100.0 * d.dac_rail_fraction);
    a.push_back({{"code", "saturated"}, {"message", buf}, {"dac_rail_fraction", d.dac_rail_fraction}});
  }
  return a;
}

}  // namespace pealab::json

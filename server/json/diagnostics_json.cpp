#include "json/diagnostics_json.hpp"

#include "json/experiment_json.hpp"

namespace pealab::json {

nlohmann::json to_json(const RunDiagnostics& d) {
  return {{"samples", d.samples},
          {"dac_rail_fraction", d.dac_rail_fraction},
          {"chatter_fraction", d.chatter_fraction},
          {"chatter_threshold", d.chatter_threshold},
          {"du_max", d.du_max},
          {"adc_range_fraction", d.adc_range_fraction},
          {"warnings", d.warnings}};
}

nlohmann::json to_json(const ConfigWarning& w) {
  return {{"code", w.code}, {"field", w.field}, {"message", w.message}};
}

nlohmann::json result_metrics(const Experiment& exp) {
  const auto& tr = exp.trace();
  const auto& cfg = exp.config();
  nlohmann::json metrics = to_json(exp.metrics());
  metrics["diagnostics"] =
      to_json(diagnose_run(tr.channel(0), tr.channel(4), tr.channel(2), cfg.backend.plant, cfg.metrics.from, cfg.metrics.to));
  return metrics;
}

}  // namespace pealab::json

#include "json/suite_json.hpp"

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>

#include "control/controller.hpp"
#include "experiment/loop_probe.hpp"
#include "json/diagnostics_json.hpp"
#include "json/experiment_json.hpp"
#include "json/loop_json.hpp"

namespace pealab::json {

nlohmann::json to_json(const SuiteRow& r) {
  nlohmann::json finals = nlohmann::json::object();
  for (const auto& [k, v] : r.finals) finals[k] = finite_or_null(v);
  nlohmann::json o = {{"controller", r.controller},
                      {"feedforward", r.feedforward},
                      {"label", column_label(r.controller, r.feedforward)},
                      {"scenario", r.scenario},
                      {"gains", to_string(r.gains)},
                      {"variant", r.variant},
                      {"stage", r.stage},
                      {"window", {{"id", r.window.id}, {"label", r.window.label}, {"from", r.window.from}, {"to", r.window.to}}},
                      {"status", to_string(r.status)},
                      {"metrics", to_json(r.metrics)},
                      {"diagnostics", to_json(r.diagnostics)},
                      {"saturated", r.saturated()},
                      {"finals", finals}};
  if (r.scenario == kLoopProbeId) o["margins"] = to_json(r.margins);
  // The paper's number beside our row where it is the same reading: the hybrid e_max is the
  // transient error after the disturbance (Section 6.2.3), so not beside the whole run.
  if (r.variant == kNominal && r.window.id != kWholeWindow && !r.feedforward)
    if (auto p = paper_table2(r.controller, r.scenario)) {
      nlohmann::json pj = nlohmann::json::object();
      if (std::isfinite(p->e_rl)) pj["e_rl"] = p->e_rl;
      if (std::isfinite(p->e_rms)) pj["e_rms"] = p->e_rms;
      if (std::isfinite(p->e_max)) pj["e_max"] = p->e_max;
      o["paper"] = pj;
    }
  return o;
}

nlohmann::json to_json(const Claim& c) {
  return {{"id", c.id},         {"text", c.text},         {"gains", to_string(c.gains)}, {"variant", c.variant},
          {"holds", c.holds},   {"evidence", c.evidence}, {"origin", to_string(c.origin)}};
}

nlohmann::json to_json(const SuiteReport& rep) {
  nlohmann::json rows = nlohmann::json::array(), claims = nlohmann::json::array();
  for (const auto& r : rep.rows) rows.push_back(to_json(r));
  for (const auto& c : rep.claims) claims.push_back(to_json(c));
  return {{"rows", rows}, {"claims", claims}};
}

nlohmann::json tuned_preset_json(std::string_view type, const TuneResult& r, int budget, std::uint64_t seed) {
  nlohmann::json params = nlohmann::json::object();
  if (const ControllerDescriptor* info = find_controller(type))
    for (std::size_t i = 0; i < info->schema.size() && i < r.params.size(); ++i)
      params[std::string(info->schema[i].name)] = r.params[i];
  nlohmann::json searched = nlohmann::json::array();
  for (const auto& d : tuning_space(type)) searched.push_back(d.name);
  return {{"type", type},
          {"gains", "tuned"},
          {"params", params},
          {"tuning",
           {{"method", "random search (half the budget, Table 1 first) then Nelder-Mead with restarts"},
            {"objective",
             "mean over sine_0.1hz..sine_10hz of log10(e_rms/um) + 2*saturated share + max(0, log10(du_max/0.1 V)); "
             "diverged = 4"},
            {"budget", budget},
            {"seed", seed},
            {"evaluations", r.evaluations},
            {"cost", r.cost},
            {"paper_cost", r.paper_cost},
            {"tuned", searched}}}};
}

std::string objective_text(const TuningTarget& target) {
  std::string ids = "sine_0.1hz..sine_10hz";
  if (!target.scenarios.empty()) {
    ids.clear();
    for (const auto& id : target.scenarios) ids += (ids.empty() ? "" : ", ") + id;
  }
  std::string s = "mean over " + ids + " of log10(e_rms/um) + 2*saturated share + max(0, log10(du_max/0.1 V)); diverged = 4";
  if (target.step_emax_weight > 0.0) {
    char w[32];
    std::snprintf(w, sizeof w, "%g", target.step_emax_weight);
    s += std::string("; with weight ") + w + " beside them: log10(e_max/um) + 2*saturated share of hybrid_2+5hz after the step";
  }
  if (std::isfinite(target.max_ms_db)) {
    char m[32];
    std::snprintf(m, sizeof m, "%g", target.max_ms_db);
    s += std::string("; infeasible (4 + min(1, excess/10 dB)) when the measured Ms exceeds ") + m + " dB";
  }
  return s;
}

nlohmann::json tuned_preset_json(std::string_view type, const TuneResult& best, const ConvergenceReport& rep,
                                 const TuningTarget& target) {
  const std::uint64_t seed = rep.seeds.empty() ? 0 : rep.seeds[rep.best].seed;
  auto doc = tuned_preset_json(type, best, rep.budget, seed);
  auto& t = doc["tuning"];
  t["stage"] = target.stage;
  t["scenarios"] = target.scenarios;  // empty: the four sines
  t["objective"] = objective_text(target);
  t["max_ms_db"] = finite_or_null(target.max_ms_db);
  t["step_emax_weight"] = target.step_emax_weight;
  nlohmann::json fixed = nlohmann::json::object();
  for (const auto& [k, v] : target.fixed) fixed[k] = v;
  t["fixed"] = fixed;
  nlohmann::json searched = nlohmann::json::array();
  for (const auto& d : searched_dims(type, target)) searched.push_back(d.name);
  t["tuned"] = searched;
  doc["convergence"] = to_json(rep);
  return doc;
}

nlohmann::json to_json(const ConvergenceReport& rep) {
  nlohmann::json seeds = nlohmann::json::array();
  for (const auto& s : rep.seeds) {
    nlohmann::json steps = nlohmann::json::array();
    for (const auto& [n, c] : s.steps) steps.push_back({n, c});
    seeds.push_back({{"seed", s.seed},
                     {"cost", s.cost},
                     {"paper_cost", s.paper_cost},
                     {"evaluations", s.evaluations},
                     {"late_improvement", s.late_improvement},
                     {"steps", steps}});
  }
  return {{"rule", "budget = budget_per_dim x dims (tuned dimensions); every seed the same budget"},
          {"budget_per_dim", rep.budget_per_dim},
          {"dims", rep.dims},
          {"budget", rep.budget},
          {"stage", rep.stage},
          {"late_share", kLateShare},
          {"best_seed", rep.seeds.empty() ? 0 : rep.seeds[rep.best].seed},
          {"spread", rep.spread()},
          {"worst_late_improvement", rep.worst_late_improvement()},
          {"seeds", seeds}};
}

namespace {
const nlohmann::json& field(const nlohmann::json& j, const char* key, const std::string& path,
                            bool (nlohmann::json::*is)() const noexcept, const char* what) {
  if (!j.is_object() || !j.contains(key) || !(j.at(key).*is)())
    throw std::invalid_argument(path + "." + key + ": missing or not " + what);
  return j.at(key);
}
}  // namespace

ConvergenceReport convergence_from_json(const nlohmann::json& j, const std::string& path) {
  using J = nlohmann::json;
  ConvergenceReport r;
  r.budget_per_dim = field(j, "budget_per_dim", path, &J::is_number_integer, "an integer").get<int>();
  r.dims = field(j, "dims", path, &J::is_number_integer, "an integer").get<int>();
  r.budget = field(j, "budget", path, &J::is_number_integer, "an integer").get<int>();
  r.stage = field(j, "stage", path, &J::is_string, "a string").get<std::string>();
  const auto& seeds = field(j, "seeds", path, &J::is_array, "an array");
  const auto best_seed = field(j, "best_seed", path, &J::is_number_unsigned, "a non-negative integer").get<std::uint64_t>();
  bool found = false;
  for (std::size_t i = 0; i < seeds.size(); ++i) {
    const std::string p = path + ".seeds[" + std::to_string(i) + "]";
    const auto& sj = seeds[i];
    SeedConvergence s;
    s.seed = field(sj, "seed", p, &J::is_number_unsigned, "a non-negative integer").get<std::uint64_t>();
    s.cost = field(sj, "cost", p, &J::is_number, "a number").get<double>();
    s.paper_cost = field(sj, "paper_cost", p, &J::is_number, "a number").get<double>();
    s.evaluations = field(sj, "evaluations", p, &J::is_number_integer, "an integer").get<int>();
    s.late_improvement = field(sj, "late_improvement", p, &J::is_number, "a number").get<double>();
    const auto& steps = field(sj, "steps", p, &J::is_array, "an array");
    for (std::size_t k = 0; k < steps.size(); ++k) {
      const auto& st = steps[k];
      if (!st.is_array() || st.size() != 2 || !st[0].is_number_integer() || !st[1].is_number())
        throw std::invalid_argument(p + ".steps[" + std::to_string(k) + "]: not [evaluation, best]");
      s.steps.emplace_back(st[0].get<int>(), st[1].get<double>());
    }
    if (s.seed == best_seed && !found) {
      r.best = r.seeds.size();
      found = true;
    }
    r.seeds.push_back(std::move(s));
  }
  return r;
}

}  // namespace pealab::json

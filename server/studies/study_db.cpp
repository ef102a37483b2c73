#include "studies/study_db.hpp"

#include <cmath>

namespace pealab::studies {

using nlohmann::json;

db::NewRun new_run(const pealab::json::Study& study, std::size_t k, const ExperimentConfig& cfg) {
  db::NewRun n;
  n.name = cfg.name;
  n.scenario = cfg.scenario;
  n.pace = "fast";
  n.controller = cfg.controller.type;
  n.backend = cfg.backend.type;
  n.config_json = pealab::json::to_json(cfg).dump();
  n.dt = cfg.dt;
  n.total_steps = cfg.total_steps();
  n.study_index = static_cast<std::int64_t>(k);
  n.study_point = study.point(k).dump();
  if (std::string p = study.preset(); !p.empty()) n.preset = std::move(p);  // provenance of every point's gains
  return n;
}

namespace {
double metric(const json& m, const char* k) {
  return m.is_object() && m.contains(k) && m[k].is_number() ? m[k].get<double>() : NAN;
}
}  // namespace

db::RunResult metrics_result(const PointResult& r) {
  db::RunResult out;
  out.status = r.status;
  if (!r.reason.empty()) out.error = r.reason;
  else if (r.status == "stopped") out.error = "the study was stopped before this point ran";
  if (!r.metrics.is_null()) out.metrics_json = r.metrics.dump();  // else NULL: it never ran
  out.e_rl = metric(r.metrics, "e_rl");
  out.e_rms = metric(r.metrics, "e_rms");
  out.e_max = metric(r.metrics, "e_max");
  out.steps_done = r.steps;
  json ev = {{"status", r.status}};
  if (out.error) ev["error"] = *out.error;
  out.final_event_json = ev.dump();
  return out;
}

void Outcome::add(std::size_t index, const std::string& status, const std::string& reason) {
  if (status == "completed" || status == "diverged") {
    ++ran;
    return;
  }
  if (status == "stopped") {
    ++stopped;
    return;
  }
  ++failed;
  if (reasons.size() < 3) reasons.push_back("point " + std::to_string(index) + ": " + reason.substr(0, 300));
}

std::string Outcome::status() const {
  if (failed == 0) return stopped ? "stopped" : "completed";
  return ran == 0 && stopped == 0 ? "failed" : "completed_with_failures";
}

std::optional<std::string> Outcome::error() const {
  if (failed == 0) return std::nullopt;
  std::string e = std::to_string(failed) + " of " + std::to_string(ran + failed + stopped) + " points failed";
  for (std::size_t i = 0; i < reasons.size(); ++i) e += (i ? "; " : ": ") + reasons[i];
  if (failed > reasons.size()) e += "; ...";
  return e;
}

db::ImportResult import_study(db::RunStore& runs, const pealab::json::Study& study, const std::vector<PointResult>& results,
                              const std::string& results_digest) {
  Outcome outcome;
  std::vector<db::StudyPointRow> rows;
  rows.reserve(results.size());
  for (const auto& r : results) {
    outcome.add(r.index, r.status, r.reason);
    rows.push_back({new_run(study, r.index, study.experiment(r.index)), metrics_result(r)});
  }
  db::NewStudy st;
  st.name = study.name();
  st.kind = study.kind();
  st.spec_json = study.spec().dump();
  st.digest = spec_digest(study.spec());
  st.points = static_cast<std::int64_t>(study.size());
  st.source = "merge";
  st.status = outcome.status();
  st.error = outcome.error();
  st.results_digest = results_digest;
  return runs.import_study(st, rows);
}

json study_json(db::StudyStore& studies, std::int64_t id) {
  const auto row = studies.get_study(id);
  if (!row) return nullptr;
  const nlohmann::ordered_json spec = nlohmann::ordered_json::parse(row->spec_json);  // axes in the order written
  json axes = json::array();
  for (const char* k : {"grid", "vary"})
    if (spec.contains(k))
      for (auto it = spec[k].begin(); it != spec[k].end(); ++it) axes.push_back(it.key());
  json runs = json::array();
  json counts = json::object();
  std::int64_t done = 0;
  for (const auto& r : studies.study_runs(id)) {
    json e = {{"index", r.index}, {"point", json::parse(r.point_json)}, {"status", r.status},
              {"metrics", r.metrics_json ? json::parse(*r.metrics_json) : json(nullptr)}, {"run_id", r.run_id},
              {"trace", r.has_trace}};
    if (r.error && r.status != "completed") e["reason"] = *r.error;
    if (db::is_terminal_status(r.status)) ++done;
    counts[r.status] = counts.value(r.status, 0) + 1;
    runs.push_back(std::move(e));
  }
  counts["missing"] = std::max<std::int64_t>(0, row->points - static_cast<std::int64_t>(runs.size()));
  json out = {{"id", row->id}, {"name", row->name}, {"kind", row->kind}, {"status", row->status},
              {"points", row->points}, {"axes", axes}, {"created_at", row->created_at}, {"source", row->source},
              {"spec", spec}, {"counts", counts},
              {"progress", row->points ? static_cast<double>(done) / static_cast<double>(row->points) : 1.0},
              {"runs", std::move(runs)}};
  if (row->error) out["error"] = *row->error;
  if (row->finished_at) out["finished_at"] = *row->finished_at;
  return out;
}

}  // namespace pealab::studies

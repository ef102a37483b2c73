#pragma once
// A study in the run store: its points as ordinary runs (metrics only unless traces are kept)
// linked to one `studies` row, and the study read back in the same shape `pealab study --json`
// prints. A point that failed is a `failed` run with its reason, never left out.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "db/run_store.hpp"
#include "db/study_store.hpp"
#include "json/study_json.hpp"
#include "studies/study_runner.hpp"

namespace pealab::studies {

/// The run row of point k (queued, linked to its point; the caller sets study_id).
db::NewRun new_run(const json::Study& study, std::size_t k, const ExperimentConfig& cfg);
/// The stored end of a metrics-only point (a failed or stopped one: NULL metrics and its reason).
db::RunResult metrics_result(const PointResult& r);

/// How a study's points ended, and what that makes the study: `completed` when every point ran
/// (completed or diverged: a divergence is a result), `completed_with_failures` when some failed,
/// `failed` when all did; `error` holds the first reasons.
struct Outcome {
  std::size_t ran = 0, failed = 0, stopped = 0;
  std::vector<std::string> reasons;  ///< "point K: why", the first few
  void add(std::size_t index, const std::string& status, const std::string& reason);
  std::string status() const;
  std::optional<std::string> error() const;
};

/// Stores merged shard results as one study (source "merge"), all or nothing. A spec merged
/// before is not stored again (outcome kAlreadyStored, or kConflict when its results differ).
db::ImportResult import_study(db::RunStore& runs, const json::Study& study, const std::vector<PointResult>& results,
                              const std::string& results_digest);

/// {"id", "name", "kind", "status", "points", "axes", "created_at", "source", "spec", "progress",
/// "counts": {STATUS: N, ..., "missing": points without a stored run}, "error"?, "runs": [{"index",
/// "point", "status", "metrics", "run_id", "trace"[, "reason"]}, ...]}; null if there is no such study.
nlohmann::json study_json(db::StudyStore& studies, std::int64_t id);

}  // namespace pealab::studies

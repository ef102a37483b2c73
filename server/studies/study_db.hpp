#pragma once
// A study in the run store: its points as ordinary runs (metrics only unless traces are kept)
// linked to one `studies` row, and the study read back in the same shape `pealab study --json`
// prints.
#include <cstdint>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "db/run_store.hpp"
#include "db/study_store.hpp"
#include "json/study_json.hpp"
#include "studies/study_runner.hpp"

namespace pealab::studies {

/// The run row of point k (queued), for RunStore::create_run.
db::NewRun new_run(const json::Study& study, std::size_t k, const ExperimentConfig& cfg);
/// The stored end of a metrics-only point.
db::RunResult metrics_result(const PointResult& r);

/// Stores finished points as one study (source "merge" for imported shards); returns its id.
std::int64_t import_study(db::RunStore& runs, db::StudyStore& studies, const json::Study& study,
                          const std::vector<PointResult>& results, const std::string& source);

/// {"id", "name", "kind", "status", "points", "axes", "created_at", "runs": [{"index", "point",
/// "status", "metrics", "run_id", "trace"[, "reason"]}, ...]}; null if there is no such study.
nlohmann::json study_json(db::StudyStore& studies, std::int64_t id);

}  // namespace pealab::studies

#pragma once
// Runs the points of a study on this machine's cores, metrics only: each point is one
// Experiment in Recording::kMetricsOnly, whose metrics and diagnostics are accumulated in the step
// loop (no trace is allocated or kept, nothing is written to a database); they equal `pealab
// run`'s, which feeds the same accumulators from its trace.
#include <atomic>
#include <cstddef>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "json/study_json.hpp"

namespace pealab::studies {

/// One finished point.
struct PointResult {
  std::size_t index = 0;
  nlohmann::json point;    ///< {PATH: VALUE}
  std::string status;      ///< completed | diverged | failed | stopped (cancelled)
  nlohmann::json metrics;  ///< json::result_metrics of the run; null when it failed or never ran
  std::string reason;      ///< why it diverged or failed (a plugin's own message when one threw)
  std::int64_t steps = 0;
};

struct RunOptions {
  unsigned threads = 0;  ///< 0: every hardware thread
  /// Called after each point with the number done so far (from worker threads).
  std::function<void(std::size_t done)> progress;
  /// Set to stop: points not yet started end as `stopped` without running.
  const std::atomic<bool>* cancel = nullptr;
};

/// Runs points [begin, end) of the study; results in point order, independent of thread timing.
std::vector<PointResult> run_points(const json::Study& study, std::size_t begin, std::size_t end, const RunOptions& options = {});

/// Runs one point (what every worker does). Never throws: a point whose run throws (a plugin's
/// create, reset or step) is `failed` with the exception's message.
PointResult run_point(const json::Study& study, std::size_t k);

/// {"index", "point", "status", "metrics"[, "reason"]}: one entry of a study's "runs".
nlohmann::json to_json(const PointResult& r);
/// Reads an entry back (shard result files); throws std::runtime_error naming what is wrong: an
/// unknown field or status, metrics missing from a point that ran (or a string, an array, more
/// than 16 KiB of them), metrics on one that did not, a failure without a reason.
PointResult point_from_json(const nlohmann::json& j);

/// FNV-1a 64 of the spec's dump (its keys in the order written), as 16 hex digits: shards of
/// one study carry it.
std::string spec_digest(const nlohmann::ordered_json& spec);

}  // namespace pealab::studies

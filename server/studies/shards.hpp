#pragma once
// A study split into shards for the engines labs already have (Slurm job arrays, Kubernetes
// Indexed Jobs): `plan` writes shard-K.json files (the whole spec plus a contiguous point range)
// and the two job files; each shard's run writes a self-contained result-K.json that carries a
// SHA-256 digest over all it holds (spec, range, points, statuses, metrics); `merge` checks every
// file (its digest, its spec against the spec digest, its range, each run against the spec's
// point) and that they are exactly shards 0..N-1 of one spec, each once, before anything is
// imported, and names the file of every problem. Documents keep their keys' order (the spec's
// axes order is its points' order).
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "json/study_json.hpp"
#include "studies/study_runner.hpp"

namespace pealab::studies {

/// A shard set that cannot be merged (unreadable, edited, missing, repeated or foreign results);
/// the message lists every problem found, each with its file.
class MergeError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

struct PlanOptions {
  std::size_t shards = 1;
  std::string image;           ///< container image of the Kubernetes Job
  std::string binary;          ///< pealab inside the image / on the cluster nodes
  unsigned threads = 2;        ///< cores each shard asks for
};

/// Writes DIR/shard-K.json (K = 0..N-1), DIR/study.slurm, DIR/study-volume.yaml (the claim) and
/// DIR/study-job.yaml. Returns the files written.
std::vector<std::filesystem::path> plan(const json::Study& study, const std::filesystem::path& dir, const PlanOptions& o);

/// Runs the shard file's points and returns its result document (with its result_digest).
/// Throws std::runtime_error when the shard is malformed or does not fit its spec.
nlohmann::ordered_json run_shard(const nlohmann::ordered_json& shard, unsigned threads);

/// The merged study of DIR's result-*.json files: the spec and every run in point order.
struct Merged {
  nlohmann::ordered_json spec;
  std::string digest;          ///< the spec digest
  std::string results_digest;  ///< SHA-256 over the files' result digests, in shard order
  std::vector<PointResult> runs;
};
/// Throws MergeError when anything is wrong with any file (see above).
Merged merge(const std::filesystem::path& dir);

}  // namespace pealab::studies

#pragma once
// A study split into shards for the engines labs already have (Slurm job arrays, Kubernetes
// Indexed Jobs): `plan` writes shard-K.json files (the whole spec plus a contiguous point range)
// and the two job files; each shard's run writes a self-contained result-K.json; `merge` checks
// that the results are exactly shards 0..N-1 of one spec, each once, before anything is imported.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "json/study_json.hpp"
#include "studies/study_runner.hpp"

namespace pealab::studies {

/// A shard set that cannot be merged (missing, repeated or foreign shards); the message lists
/// every problem found.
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

/// Runs the shard file's points and returns its result document.
nlohmann::json run_shard(const nlohmann::json& shard, unsigned threads);

/// The merged study of DIR's result-*.json files: the spec and every run in point order.
struct Merged {
  nlohmann::json spec;
  std::string digest;
  std::vector<PointResult> runs;
};
/// Throws MergeError on a missing, repeated, foreign or incomplete shard.
Merged merge(const std::filesystem::path& dir);

}  // namespace pealab::studies

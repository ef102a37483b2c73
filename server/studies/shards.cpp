#include "studies/shards.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <set>
#include <sstream>

#include "json/json_body.hpp"

namespace pealab::studies {

namespace fs = std::filesystem;
using nlohmann::json;

namespace {

void write_file(const fs::path& p, const std::string& text) {
  std::ofstream out(p, std::ios::binary);
  out << text;
  out.close();
  if (!out) throw std::runtime_error("cannot write '" + p.string() + "'");
}

std::string slurm_script(const fs::path& dir, std::size_t n, const PlanOptions& o) {
  std::ostringstream s;
  s << "#!/bin/bash\n"
       "# A Slurm job array: one task per shard of this study. Submit with `sbatch study.slurm`\n"
       "# from a node that sees this directory; then `pealab study merge DIR --db PATH`.\n"
       "#SBATCH --job-name=pealab-study\n"
       "#SBATCH --array=0-" << (n - 1) << "\n"
       "#SBATCH --cpus-per-task=" << o.threads << "\n"
       "#SBATCH --output=slurm-%A_%a.out\n"
       "set -euo pipefail\n"
       "STUDY_DIR=\"${STUDY_DIR:-" << fs::absolute(dir).string() << "}\"\n"
       "PEALAB=\"${PEALAB:-" << o.binary << "}\"\n"
       "exec \"$PEALAB\" study run-shard \"$STUDY_DIR/shard-${SLURM_ARRAY_TASK_ID}.json\" --threads \"${SLURM_CPUS_PER_TASK:-"
    << o.threads << "}\"\n";
  return s.str();
}

// Kubernetes objects are named after the spec's digest, so two planned studies never collide.
std::string k8s_name(const std::string& digest) { return "pealab-study-" + digest.substr(0, 8); }

// The image runs as uid/gid 10001 (pealab, docker/Dockerfile): fsGroup makes a volume that
// supports ownership management writable by it (for NFS the export must allow gid 10001).
std::string k8s_security(const std::string& indent) {
  return indent + "securityContext: {runAsUser: 10001, runAsGroup: 10001, runAsNonRoot: true, fsGroup: 10001}\n";
}

// The end of a pod spec at `indent`: its one container mounts the claim at /study.
std::string k8s_study_mount(const std::string& indent, const std::string& claim) {
  return indent + "    volumeMounts:\n" + indent + "      - {name: study, mountPath: /study}\n" + indent + "volumes:\n" + indent +
         "  - name: study\n" + indent + "    persistentVolumeClaim: {claimName: " + claim + "}\n";
}

// The volume of the study: a ReadWriteMany claim (every shard's pod mounts it at once, on any
// node) and a small pod holding it for `kubectl cp` of the shard files in and the results out.
std::string k8s_volume(const PlanOptions& o, const std::string& digest) {
  const std::string name = k8s_name(digest);
  std::ostringstream s;
  s << "# The volume of pealab study " << digest.substr(0, 8) << ": apply this first, copy the shard files in, then apply\n"
       "# study-job.yaml (web/docs/guides/studies.md, \"Kubernetes\"):\n"
       "#   kubectl apply -f study-volume.yaml && kubectl wait --for=condition=Ready pod/" << name << "-files\n"
       "#   kubectl cp . " << name << "-files:/study\n"
       "# ReadWriteMany: every shard's pod mounts the claim at the same time, on any node; the\n"
       "# storage class must offer it (NFS, CephFS, Azure Files, EFS...; set storageClassName below).\n"
       "apiVersion: v1\n"
       "kind: PersistentVolumeClaim\n"
       "metadata:\n"
       "  name: " << name << "\n"
       "  labels: {app.kubernetes.io/name: pealab, pealab/study: \"" << digest.substr(0, 8) << "\"}\n"
       "spec:\n"
       "  accessModes: [ReadWriteMany]\n"
       "  # storageClassName: nfs-client\n"
       "  resources:\n"
       "    requests: {storage: 1Gi}\n"
       "---\n"
       "# Holds the claim for kubectl cp (needs tar, which the image has); delete it with the claim.\n"
       "apiVersion: v1\n"
       "kind: Pod\n"
       "metadata:\n"
       "  name: " << name << "-files\n"
       "  labels: {app.kubernetes.io/name: pealab, pealab/study: \"" << digest.substr(0, 8) << "\"}\n"
       "spec:\n"
    << k8s_security("  ") <<
       "  containers:\n"
       "    - name: files\n"
       "      image: " << o.image << "\n"
       "      command: [\"sleep\", \"infinity\"]\n"
    << k8s_study_mount("  ", name);
  return s.str();
}

std::string k8s_manifest(std::size_t n, const PlanOptions& o, const std::string& digest) {
  // An Indexed Job: Kubernetes sets JOB_COMPLETION_INDEX to 0..N-1 in each pod. The shard files
  // and results live on the claim of study-volume.yaml, mounted at /study.
  const std::string name = k8s_name(digest);
  std::ostringstream s;
  s << "# pealab study shards as a Kubernetes Indexed Job (one pod per shard index). Apply study-volume.yaml\n"
       "# first and copy this directory onto its claim, then:\n"
       "#   kubectl apply -f study-job.yaml && kubectl wait --for=condition=complete --timeout=24h job/" << name << "\n"
       "#   kubectl cp " << name << "-files:/study results && pealab study merge results --db PATH\n"
       "# The image: `buildah bud -f docker/Dockerfile -t " << o.image << " .` (README \"Container\"), pushed where\n"
       "# the cluster pulls from (then plan with --image REGISTRY/pealab:TAG).\n"
       "apiVersion: batch/v1\n"
       "kind: Job\n"
       "metadata:\n"
       "  name: " << name << "\n"
       "  labels: {app.kubernetes.io/name: pealab, pealab/study: \"" << digest.substr(0, 8) << "\"}\n"
       "spec:\n"
       "  completionMode: Indexed\n"
       "  completions: " << n << "\n"
       "  parallelism: " << n << "\n"
       "  # A shard that fails is retried twice; when more indexes than this fail (a bad image, a\n"
       "  # volume it cannot write), the Job stops instead of spending every index's retries.\n"
       "  backoffLimitPerIndex: 2\n"
       "  maxFailedIndexes: " << std::max<std::size_t>(1, (n + 9) / 10) << "\n"
       "  # The finished Job and its pods are removed after a day; the results stay on the claim.\n"
       "  ttlSecondsAfterFinished: 86400\n"
       "  template:\n"
       "    metadata:\n"
       "      labels: {app.kubernetes.io/name: pealab, pealab/study: \"" << digest.substr(0, 8) << "\"}\n"
       "    spec:\n"
       "      restartPolicy: Never\n"
    << k8s_security("      ") <<
       "      containers:\n"
       "        - name: shard\n"
       "          image: " << o.image << "\n"
       "          command: [\"sh\", \"-c\", \"exec /usr/local/bin/pealab study run-shard /study/shard-$JOB_COMPLETION_INDEX.json --threads "
    << o.threads << "\"]\n"
       "          resources:\n"
       "            requests: {cpu: \"" << o.threads << "\"}\n"
    << k8s_study_mount("      ", name);
  return s.str();
}

json read_json(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot read '" + p.string() + "'");
  std::ostringstream os;
  os << in.rdbuf();
  return json::parse(os.str());
}

}  // namespace

std::vector<fs::path> plan(const pealab::json::Study& study, const fs::path& dir, const PlanOptions& o) {
  if (o.shards == 0 || o.shards > 10000) throw std::invalid_argument("--shards: expected 1 to 10000");
  if (o.shards > study.size())
    throw std::invalid_argument("--shards: " + std::to_string(o.shards) + " shards for " + std::to_string(study.size()) +
                                " points would leave shards empty");
  fs::create_directories(dir);
  const std::string digest = spec_digest(study.spec());
  std::vector<fs::path> files;
  const auto ranges = study::shard_ranges(study.size(), o.shards);
  for (std::size_t k = 0; k < ranges.size(); ++k) {
    const json shard = {{"pealab_study_shard", 1},   {"digest", digest},           {"shard", k},
                        {"shards", o.shards},        {"begin", ranges[k].first},   {"end", ranges[k].second},
                        {"points", study.size()},    {"spec", study.spec()}};
    files.push_back(dir / ("shard-" + std::to_string(k) + ".json"));
    write_file(files.back(), shard.dump() + "\n");
  }
  files.push_back(dir / "study.slurm");
  write_file(files.back(), slurm_script(dir, o.shards, o));
  fs::permissions(files.back(), fs::perms::owner_exec | fs::perms::group_exec, fs::perm_options::add);
  files.push_back(dir / "study-volume.yaml");
  write_file(files.back(), k8s_volume(o, digest));
  files.push_back(dir / "study-job.yaml");
  write_file(files.back(), k8s_manifest(o.shards, o, digest));
  return files;
}

json run_shard(const json& shard, unsigned threads) {
  for (const char* k : {"pealab_study_shard", "digest", "shard", "shards", "begin", "end", "points", "spec"})
    if (!shard.contains(k)) throw std::runtime_error(std::string("not a shard file: no \"") + k + "\"");
  const pealab::json::Study study = pealab::json::Study::parse(shard["spec"]);
  if (spec_digest(study.spec()) != shard["digest"].get<std::string>())
    throw std::runtime_error("the shard's spec does not match its digest (edited after planning?)");
  const auto begin = shard["begin"].get<std::size_t>(), end = shard["end"].get<std::size_t>();
  if (shard["points"].get<std::size_t>() != study.size() || end > study.size() || begin > end)
    throw std::runtime_error("the shard's range [" + std::to_string(begin) + ", " + std::to_string(end) +
                             ") does not fit its study of " + std::to_string(study.size()) + " points");
  RunOptions ro;
  ro.threads = threads;
  json runs = json::array();
  for (const auto& r : run_points(study, begin, end, ro)) runs.push_back(to_json(r));
  json out = shard;
  out.erase("pealab_study_shard");
  out["pealab_study_result"] = 1;
  out["version"] = PEALAB_VERSION;
  out["runs"] = std::move(runs);
  return out;
}

Merged merge(const fs::path& dir) {
  if (!fs::is_directory(dir)) throw MergeError("'" + dir.string() + "' is not a directory");
  std::vector<fs::path> files;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (e.is_regular_file() && n.rfind("result-", 0) == 0 && e.path().extension() == ".json") files.push_back(e.path());
  }
  std::sort(files.begin(), files.end());
  if (files.empty()) throw MergeError("no result-*.json files in '" + dir.string() + "' (run `pealab study run-shard` first)");
  std::vector<std::string> problems;
  std::map<std::size_t, std::vector<std::pair<fs::path, json>>> by_shard;
  std::set<std::string> digests;
  std::size_t shards = 0;
  for (const auto& f : files) {
    json r;
    try {
      r = read_json(f);
    } catch (const std::exception& e) {
      problems.push_back(f.filename().string() + ": unreadable (" + e.what() + ")");
      continue;
    }
    if (!r.is_object() || !r.contains("pealab_study_result") || !r.contains("runs") || !r.contains("shard") ||
        !r.contains("digest") || !r.contains("shards")) {
      problems.push_back(f.filename().string() + ": not a study shard result");
      continue;
    }
    digests.insert(r["digest"].get<std::string>());
    shards = std::max(shards, r["shards"].get<std::size_t>());
    by_shard[r["shard"].get<std::size_t>()].emplace_back(f, std::move(r));
  }
  if (digests.size() > 1) problems.push_back("results of " + std::to_string(digests.size()) + " different studies (spec digests differ)");
  std::vector<std::size_t> missing;
  for (std::size_t k = 0; k < shards; ++k)
    if (!by_shard.count(k)) missing.push_back(k);
  if (!missing.empty()) {
    std::string list;
    for (auto k : missing) list += (list.empty() ? "" : ", ") + std::to_string(k);
    problems.push_back("missing shard" + std::string(missing.size() > 1 ? "s " : " ") + list + " of " +
                       std::to_string(shards) + " (no result file)");
  }
  for (const auto& [k, v] : by_shard) {
    if (v.size() > 1) {
      std::string list;
      for (const auto& [f, _] : v) list += (list.empty() ? "" : ", ") + f.filename().string();
      problems.push_back("shard " + std::to_string(k) + " appears " + std::to_string(v.size()) + " times (" + list + ")");
    }
    if (k >= shards) problems.push_back("shard " + std::to_string(k) + " is beyond the " + std::to_string(shards) + " planned");
  }
  if (!problems.empty()) {
    std::string msg = "cannot merge '" + dir.string() + "':";
    for (const auto& p : problems) msg += "\n  " + p;
    throw MergeError(msg);
  }
  Merged m;
  const json& first = by_shard.begin()->second.front().second;
  m.spec = first["spec"];
  m.digest = first["digest"].get<std::string>();
  const std::size_t points = first["points"].get<std::size_t>();
  for (const auto& [k, v] : by_shard) {
    const json& r = v.front().second;
    const auto begin = r["begin"].get<std::size_t>(), end = r["end"].get<std::size_t>();
    if (begin != m.runs.size() || r["runs"].size() != end - begin)
      throw MergeError("shard " + std::to_string(k) + " covers points [" + std::to_string(begin) + ", " + std::to_string(end) +
                       ") with " + std::to_string(r["runs"].size()) + " runs; expected to start at point " +
                       std::to_string(m.runs.size()));
    for (const auto& e : r["runs"]) {
      PointResult p = point_from_json(e);
      if (p.index != m.runs.size()) throw MergeError("shard " + std::to_string(k) + " lists point " + std::to_string(p.index) +
                                                     " out of order");
      m.runs.push_back(std::move(p));
    }
  }
  if (m.runs.size() != points)
    throw MergeError("the shards hold " + std::to_string(m.runs.size()) + " of the study's " + std::to_string(points) + " points");
  return m;
}

}  // namespace pealab::studies

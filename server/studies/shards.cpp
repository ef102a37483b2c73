#include "studies/shards.hpp"

#include <algorithm>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "json/json_body.hpp"
#include "plugins/sha256.hpp"
#include "presets/builtin_lookup.hpp"

namespace pealab::studies {

namespace fs = std::filesystem;
using nlohmann::json;
using nlohmann::ordered_json;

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

std::string read_text(const fs::path& p, std::uintmax_t max_bytes) {
  std::error_code ec;
  const auto size = fs::file_size(p, ec);
  if (!ec && size > max_bytes)
    throw std::runtime_error("larger than " + std::to_string(max_bytes >> 20) + " MiB");
  std::ifstream in(p, std::ios::binary);
  if (!in) throw std::runtime_error("cannot be read");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// The digest a result file carries over everything else it holds (spec, range, points, statuses,
// metrics, reasons): SHA-256 of the document's dump without "result_digest". Parsing a file and
// dumping it again gives the bytes it was written with (keys in their order, numbers shortest
// round trip), so a file is checked as it was written.
std::string content_digest(ordered_json doc) {
  doc.erase("result_digest");
  return plugins::sha256_hex(doc.dump());
}

bool is_index(const ordered_json& v) { return v.is_number_unsigned(); }

// The fields of a shard or result document with the types they must have; the first problem.
std::string shape_problem(const ordered_json& d, const char* kind) {
  if (!d.is_object()) return std::string("not a study ") + kind + " (not a JSON object)";
  const char* marker = std::string(kind) == "shard" ? "pealab_study_shard" : "pealab_study_result";
  if (!d.contains(marker)) return std::string("not a study ") + kind + " (no \"" + marker + "\")";
  if (d[marker] != 1) return std::string("\"") + marker + "\" is " + d[marker].dump().substr(0, 40) + "; this pealab reads 1";
  if (!d.contains("digest") || !d["digest"].is_string()) return "\"digest\" is missing or not a string";
  for (const char* k : {"shard", "shards", "begin", "end", "points"})
    if (!d.contains(k) || !is_index(d[k]))
      return std::string("\"") + k + "\" is " + (d.contains(k) ? d[k].dump().substr(0, 40) : std::string("missing")) +
             "; expected a non-negative integer";
  if (d["shards"].get<std::size_t>() == 0) return "\"shards\" is 0";
  if (d["shard"].get<std::size_t>() >= d["shards"].get<std::size_t>())
    return "\"shard\" " + d["shard"].dump() + " is not below \"shards\" " + d["shards"].dump();
  if (!d.contains("spec") || !d["spec"].is_object()) return "\"spec\" is missing or not an object";
  if (std::string(kind) == "result") {
    if (!d.contains("runs") || !d["runs"].is_array()) return "\"runs\" is missing or not an array";
    if (!d.contains("result_digest") || !d["result_digest"].is_string()) return "\"result_digest\" is missing";
  }
  return {};
}

// Checks a shard's spec against its digest, its point count and its range; returns the study.
pealab::json::Study checked_study(const ordered_json& d) {
  // A cluster task has no database: controller.preset resolves among the built-in gain sets only.
  pealab::json::Study study = pealab::json::Study::parse(d["spec"], {}, presets::builtin_lookup());
  if (spec_digest(study.spec()) != d["digest"].get<std::string>())
    throw std::runtime_error("its spec does not match its spec digest (edited after planning?)");
  const auto n = d["points"].get<std::size_t>(), shards = d["shards"].get<std::size_t>();
  if (n != study.size())
    throw std::runtime_error("it says " + std::to_string(n) + " points; its spec has " + std::to_string(study.size()));
  if (shards > study.size())
    throw std::runtime_error("it says " + std::to_string(shards) + " shards for " + std::to_string(study.size()) + " points");
  const auto k = d["shard"].get<std::size_t>();
  const auto want = study::shard_ranges(study.size(), shards)[k];
  const auto begin = d["begin"].get<std::size_t>(), end = d["end"].get<std::size_t>();
  if (begin != want.first || end != want.second)
    throw std::runtime_error("it covers points [" + std::to_string(begin) + ", " + std::to_string(end) + "); shard " +
                             std::to_string(k) + " of " + std::to_string(shards) + " is [" + std::to_string(want.first) +
                             ", " + std::to_string(want.second) + ")");
  return study;
}

std::string show(const nlohmann::json& v) {
  std::string s = v.dump();
  return s.size() > 120 ? s.substr(0, 117) + "..." : s;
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
    ordered_json shard = ordered_json::object();
    shard["pealab_study_shard"] = 1;
    shard["digest"] = digest;
    shard["shard"] = k;
    shard["shards"] = o.shards;
    shard["begin"] = ranges[k].first;
    shard["end"] = ranges[k].second;
    shard["points"] = study.size();
    shard["spec"] = study.spec();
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

ordered_json run_shard(const ordered_json& shard, unsigned threads) {
  if (const std::string why = shape_problem(shard, "shard"); !why.empty()) throw std::runtime_error(why);
  const pealab::json::Study study = checked_study(shard);
  RunOptions ro;
  ro.threads = threads;
  ordered_json runs = ordered_json::array();
  const auto begin = shard["begin"].get<std::size_t>(), end = shard["end"].get<std::size_t>();
  for (const auto& r : run_points(study, begin, end, ro)) runs.push_back(ordered_json(to_json(r)));
  ordered_json out = ordered_json::object();
  out["pealab_study_result"] = 1;
  for (const char* k : {"digest", "shard", "shards", "begin", "end", "points", "spec"}) out[k] = shard[k];
  out["version"] = PEALAB_VERSION;
  out["runs"] = std::move(runs);
  out["result_digest"] = content_digest(out);
  return out;
}

Merged merge(const fs::path& dir) {
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) throw MergeError("'" + dir.string() + "' is not a directory");
  // Every entry named result-*.json is looked at; one that is not a regular file (a directory, a
  // FIFO that would block a read, a dangling or looping symlink) is a problem naming it.
  std::vector<fs::path> files;
  std::vector<std::string> problems;
  fs::directory_iterator it(dir, ec), no_more;
  if (ec) throw MergeError("cannot list '" + dir.string() + "': " + ec.message());
  for (; it != no_more; it.increment(ec)) {
    if (ec) throw MergeError("cannot list '" + dir.string() + "': " + ec.message());
    const std::string n = it->path().filename().string();
    if (n.rfind("result-", 0) != 0 || it->path().extension() != ".json") continue;
    std::error_code sec;
    const auto st = fs::status(it->path(), sec);  // follows a symlink
    if (sec) problems.push_back(n + ": unreadable (" + sec.message() + ")");
    else if (!fs::is_regular_file(st)) problems.push_back(n + ": not a regular file");
    else files.push_back(it->path());
  }
  std::sort(files.begin(), files.end());
  std::sort(problems.begin(), problems.end());
  if (files.empty() && problems.empty())
    throw MergeError("no result-*.json files in '" + dir.string() + "' (run `pealab study run-shard` first)");

  // 1. Each file on its own: readable, well-formed, untouched since it was written.
  struct File {
    std::string name;
    ordered_json doc;
  };
  std::vector<File> good;
  for (const auto& f : files) {
    const std::string name = f.filename().string();
    ordered_json d;
    try {
      d = pealab::json::parse_ordered(read_text(f, std::uintmax_t{1} << 30));
    } catch (const std::exception& e) {
      problems.push_back(name + ": unreadable (" + std::string(e.what()).substr(0, 300) + ")");
      continue;
    }
    if (const std::string why = shape_problem(d, "result"); !why.empty()) {
      problems.push_back(name + ": " + why);
      continue;
    }
    if (content_digest(d) != d["result_digest"].get<std::string>()) {
      problems.push_back(name + ": its content does not match its digest (edited after `pealab study run-shard` wrote it?)");
      continue;
    }
    good.push_back({name, std::move(d)});
  }

  // 2. One study: the spec digest most files carry (ties: the first file's); the others are foreign.
  std::map<std::string, std::size_t> votes;
  for (const auto& f : good) ++votes[f.doc["digest"].get<std::string>()];
  std::string digest;
  std::size_t best = 0;
  const File* main = nullptr;  // the first file of the study
  for (const auto& f : good) {
    const std::string d = f.doc["digest"].get<std::string>();
    if (votes[d] > best) {
      best = votes[d];
      digest = d;
      main = &f;
    }
  }
  const auto name_of = [](const ordered_json& doc) {
    return doc["spec"].contains("name") ? doc["spec"]["name"].dump().substr(0, 80) : std::string("an unnamed study");
  };
  std::optional<pealab::json::Study> study;
  std::size_t shards = 0;
  std::map<std::size_t, std::vector<const File*>> by_shard;
  for (const auto& f : good) {
    const std::string d = f.doc["digest"].get<std::string>();
    if (d != digest) {
      problems.push_back(f.name + ": a result of another study (" + name_of(f.doc) + ", spec digest " + d.substr(0, 16) +
                         "; " + main->name + " and the others are of " + name_of(main->doc) + ", spec digest " +
                         digest.substr(0, 16) + ")");
      continue;
    }
    std::optional<pealab::json::Study> mine;
    try {
      mine.emplace(checked_study(f.doc));
    } catch (const std::exception& e) {
      problems.push_back(f.name + ": " + std::string(e.what()).substr(0, 400));
      continue;
    }
    const auto n = f.doc["shards"].get<std::size_t>();
    if (shards == 0) shards = n;
    if (n != shards) {
      problems.push_back(f.name + ": says " + std::to_string(n) + " shards; the first result says " + std::to_string(shards));
      continue;
    }
    // Every run is the spec's point, in order, with a status and metrics that fit it.
    const auto begin = f.doc["begin"].get<std::size_t>(), end = f.doc["end"].get<std::size_t>();
    const auto& runs = f.doc["runs"];
    std::string bad;
    if (runs.size() != end - begin)
      bad = "holds " + std::to_string(runs.size()) + " runs for points [" + std::to_string(begin) + ", " +
            std::to_string(end) + ")";
    for (std::size_t i = 0; bad.empty() && i < runs.size(); ++i) {
      try {
        const PointResult p = point_from_json(nlohmann::json(runs[i]));
        if (p.index != begin + i) bad = "run " + std::to_string(i) + " is point " + std::to_string(p.index) +
                                        "; expected point " + std::to_string(begin + i);
        else if (p.point != mine->point(p.index))
          bad = "point " + std::to_string(p.index) + " is " + show(p.point) + "; the spec's point " +
                std::to_string(p.index) + " is " + show(mine->point(p.index));
      } catch (const std::exception& e) {
        bad = std::string(e.what()).substr(0, 300);
      }
    }
    if (!bad.empty()) {
      problems.push_back(f.name + ": " + bad);
      continue;
    }
    if (!study) study = std::move(mine);
    by_shard[f.doc["shard"].get<std::size_t>()].push_back(&f);
  }

  // 3. Shards 0..N-1, each once.
  if (study) {
    std::vector<std::size_t> missing;
    for (std::size_t k = 0; k < shards; ++k)
      if (!by_shard.count(k)) missing.push_back(k);
    if (!missing.empty()) {
      std::string list;
      for (auto k : missing) list += (list.empty() ? "" : ", ") + std::to_string(k);
      problems.push_back("missing shard" + std::string(missing.size() > 1 ? "s " : " ") + list + " of " +
                         std::to_string(shards) + " (no good result file)");
    }
    for (const auto& [k, v] : by_shard) {
      if (v.size() < 2) continue;
      std::string list;
      for (const File* f : v) list += (list.empty() ? "" : ", ") + f->name;
      problems.push_back("shard " + std::to_string(k) + " appears " + std::to_string(v.size()) + " times (" + list + ")");
    }
  } else if (problems.empty()) {
    problems.push_back("no usable result file");
  }
  if (!problems.empty()) {
    std::string msg = "cannot merge '" + dir.string() + "' (nothing was stored):";
    for (const auto& p : problems) msg += "\n  " + p;
    throw MergeError(msg);
  }

  Merged m;
  m.spec = study->spec();
  m.digest = digest;
  std::string digests;
  for (const auto& [k, v] : by_shard) {
    const ordered_json& r = v.front()->doc;
    digests += r["result_digest"].get<std::string>();
    for (const auto& e : r["runs"]) m.runs.push_back(point_from_json(nlohmann::json(e)));
  }
  m.results_digest = plugins::sha256_hex(digests);
  return m;
}

}  // namespace pealab::studies

// pealab study SPEC [--json]: a sweep or Monte-Carlo study on this machine's cores, metrics only.
// pealab study plan SPEC --shards N --out DIR | run-shard DIR/shard-K.json | merge DIR --db PATH:
// the same study split over a Slurm job array or a Kubernetes Indexed Job, then imported.
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>

#include "cli/commands.hpp"
#include "db/run_store.hpp"
#include "db/sqlite.hpp"
#include "db/study_store.hpp"
#include "json/study_json.hpp"
#include "studies/shards.hpp"
#include "studies/study_db.hpp"
#include "studies/study_runner.hpp"
#include "presets/builtin_lookup.hpp"

namespace pealab::cli {

namespace {
namespace fs = std::filesystem;
using nlohmann::json;

struct StudyOptions {
  std::string spec, out, db, image, binary;
  bool json = false;
  unsigned threads = 0;
  std::size_t shards = 0;
};

std::string read_text(const std::string& path) {
  if (path == "-") {
    std::ostringstream os;
    os << std::cin.rdbuf();
    return os.str();
  }
  std::error_code ec;  // a looping symlink is "cannot read", not an abort
  if (fs::is_directory(path, ec)) throw pealab::json::ConfigError("", "'" + path + "' is a directory, not a study spec");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw pealab::json::ConfigError("", "cannot read '" + path + "'");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

// Parses the spec or prints the error (naming the axis / point and path) and returns nullopt.
std::optional<pealab::json::Study> load_study(const std::string& path, const char* cmd) {
  try {
    // controller.preset in the base: the built-in gain sets (no database here).
    return pealab::json::Study::parse_text(read_text(path), {}, presets::builtin_lookup());
  } catch (const pealab::json::ConfigError& e) {
    std::cerr << "pealab " << cmd << ": bad study spec: " << e.what() << "\n";
    return std::nullopt;
  }
}

// One line per point: the axis values, the status and two metrics (6 significant digits).
void print_table(const std::vector<std::string>& axes, const std::vector<studies::PointResult>& runs) {
  auto cell = [](const json& v) {
    if (v.is_string()) return v.get<std::string>();
    if (!v.is_number_float()) return v.is_null() ? std::string("-") : v.dump();
    std::ostringstream os;
    os << std::setprecision(6) << v.get<double>();
    return os.str();
  };
  std::vector<int> width;
  for (const auto& a : axes) width.push_back(std::max<int>(12, static_cast<int>(a.size()) + 2));
  std::cout << std::left;
  for (std::size_t i = 0; i < axes.size(); ++i) std::cout << std::setw(width[i]) << axes[i];
  std::cout << std::setw(11) << "status" << std::setw(13) << "e_rms (um)" << "e_rl (%)\n";
  for (const auto& r : runs) {
    for (std::size_t i = 0; i < axes.size(); ++i) std::cout << std::setw(width[i]) << cell(r.point[axes[i]]);
    const json none;
    const json& m = r.metrics;
    std::cout << std::setw(11) << r.status << std::setw(13) << cell(m.is_object() ? m["e_rms"] : none)
              << cell(m.is_object() ? m["e_rl"] : none) << "\n";
  }
}

int run_study(const StudyOptions& o) {
  auto study = load_study(o.spec, "study");
  if (!study) return kExitBadInput;
  studies::RunOptions ro;
  ro.threads = o.threads;
  const auto runs = studies::run_points(*study, 0, study->size(), ro);
  studies::Outcome outcome;
  for (const auto& r : runs) outcome.add(r.index, r.status, r.reason);
  if (o.json) {
    json out = {{"name", study->name()}, {"kind", study->kind()}, {"axes", study->axes()}, {"points", study->size()},
                {"status", outcome.status()}};
    if (const auto e = outcome.error()) out["error"] = *e;
    json list = json::array();
    for (const auto& r : runs) list.push_back(studies::to_json(r));
    out["runs"] = std::move(list);
    std::cout << out.dump() << "\n";
  } else {
    print_table(study->axes(), runs);
  }
  // Failed points (a plugin that threw) fail the command, after every point was reported.
  if (const auto e = outcome.error()) {
    std::cerr << "pealab study: " << *e << "\n";
    return 1;
  }
  return 0;
}

int plan_study(const StudyOptions& o) {
  auto study = load_study(o.spec, "study plan");
  if (!study) return kExitBadInput;
  studies::PlanOptions po;
  po.shards = o.shards;
  // The tag the README's container build makes; the absolute path of this pealab, so the
  // script runs on nodes without pealab on PATH (a shared file system; $PEALAB overrides).
  po.image = o.image.empty() ? std::string("pealab:dev") : o.image;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  po.binary = !o.binary.empty() ? o.binary : !ec && self.is_absolute() ? self.string() : std::string("pealab");
  po.threads = o.threads ? o.threads : 2;
  try {
    for (const auto& f : studies::plan(*study, o.out, po)) std::cout << f.string() << "\n";
  } catch (const std::invalid_argument& e) {
    std::cerr << "pealab study plan: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "pealab study plan: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

int run_shard(const StudyOptions& o) {
  nlohmann::ordered_json shard;
  try {
    shard = pealab::json::parse_ordered(read_text(o.spec));
  } catch (const std::exception& e) {
    std::cerr << "pealab study run-shard: cannot read shard '" << o.spec << "': " << e.what() << "\n";
    return kExitBadInput;
  }
  nlohmann::ordered_json result;
  try {
    result = studies::run_shard(shard, o.threads);
  } catch (const std::exception& e) {
    std::cerr << "pealab study run-shard: '" << o.spec << "': " << e.what() << "\n";
    return kExitBadInput;
  }
  fs::path out = o.out;
  if (out.empty()) out = fs::path(o.spec).parent_path() / ("result-" + std::to_string(result["shard"].get<std::size_t>()) + ".json");
  // Write beside, then rename: a half-written result is never mistaken for a finished shard.
  const fs::path tmp = out.string() + ".partial";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << result.dump() << "\n";
    f.close();
    if (!f) {
      std::cerr << "pealab study run-shard: cannot write '" << tmp.string() << "'\n";
      return 1;
    }
  }
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) {
    std::cerr << "pealab study run-shard: cannot write '" << out.string() << "': " << ec.message() << "\n";
    return 1;
  }
  std::cout << out.string() << "\n";
  return 0;
}

int merge_study(const StudyOptions& o) {
  studies::Merged m;
  try {
    m = studies::merge(o.spec);
  } catch (const studies::MergeError& e) {
    std::cerr << "pealab study merge: " << e.what() << "\n";
    return 1;
  }
  try {
    const pealab::json::Study study = pealab::json::Study::parse(m.spec, {}, presets::builtin_lookup());
    db::RunStore store(o.db, {.readers = 1, .version = PEALAB_VERSION});
    db::StudyStore st(o.db);
    const db::ImportResult r = studies::import_study(store, study, m.runs, m.results_digest);
    if (r.outcome == db::ImportOutcome::kConflict) {
      std::cerr << "pealab study merge: study " << r.id << " in " << o.db
                << " already holds other results of this spec (spec digest " << m.digest
                << "); nothing was stored (delete that study first to replace it)\n";
      return 1;
    }
    if (o.json) {
      std::cout << studies::study_json(st, r.id).dump() << "\n";
    } else if (r.outcome == db::ImportOutcome::kAlreadyStored) {
      std::cout << "study " << r.id << ": already merged into " << o.db << " (the same results); nothing stored again\n";
    } else {
      const auto row = st.get_study(r.id);
      std::cout << "study " << r.id << ": " << m.runs.size() << " runs imported into " << o.db << " ("
                << (row ? row->status : std::string("?")) << (row && row->error ? ": " + *row->error : std::string()) << ")\n";
    }
  } catch (const pealab::json::ConfigError& e) {
    std::cerr << "pealab study merge: the shards' spec is invalid: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::exception& e) {
    std::cerr << "pealab study merge: " << e.what() << " (nothing was stored)\n";
    return 1;
  }
  return 0;
}

void fail_on(int rc) {
  if (rc != 0) throw CLI::RuntimeError(rc);
}
}  // namespace

void add_study_command(CLI::App& app) {
  auto o = std::make_shared<StudyOptions>();
  auto* cmd = app.add_subcommand("study", "Run a study (grid sweep or Monte-Carlo) of one base experiment, metrics only");
  cmd->add_option("spec", o->spec, "study spec JSON file ('-' for stdin)");
  cmd->add_flag("--json", o->json, "print {\"runs\": [{\"point\", \"status\", \"metrics\"}, ...]} as one JSON object");
  cmd->add_option("--threads", o->threads, "worker threads (default: every core)");
  cmd->require_subcommand(0, 1);

  auto* plan = cmd->add_subcommand("plan", "Split a study into shard files plus a Slurm array script and a Kubernetes Indexed Job");
  plan->add_option("spec", o->spec, "study spec JSON file")->required();
  plan->add_option("--shards", o->shards, "number of shards")->required()->check(CLI::Range(1, 10000));
  plan->add_option("--out", o->out, "directory for shard-K.json, study.slurm, study-volume.yaml, study-job.yaml")->required();
  plan->add_option("--image", o->image, "container image of the Kubernetes Job (default pealab:dev, the README's build)");
  plan->add_option("--pealab", o->binary, "pealab on the Slurm nodes (default: the absolute path of this pealab; $PEALAB overrides at run time)");
  plan->add_option("--threads", o->threads, "cores per shard (default 2)");
  plan->callback([o] { fail_on(plan_study(*o)); });

  auto* shard = cmd->add_subcommand("run-shard", "Run one shard file and write its self-contained result-K.json beside it");
  shard->add_option("shard", o->spec, "DIR/shard-K.json")->required();
  shard->add_option("--out", o->out, "result file (default: result-K.json next to the shard)");
  shard->add_option("--threads", o->threads, "worker threads (default: every core)");
  shard->callback([o] { fail_on(run_shard(*o)); });

  auto* merge = cmd->add_subcommand("merge", "Check the shard results of DIR and import them into the run store as one study");
  merge->add_option("dir", o->spec, "directory of result-K.json files")->required();
  merge->add_option("--db", o->db, "SQLite run store")->required();
  merge->add_flag("--json", o->json, "print the merged study as stored (same runs list as pealab study --json)");
  merge->callback([o] { fail_on(merge_study(*o)); });

  cmd->callback([o, cmd] {
    if (!cmd->get_subcommands().empty()) return;
    if (o->spec.empty()) throw CLI::RequiredError("spec");
    fail_on(run_study(*o));
  });
}

}  // namespace pealab::cli

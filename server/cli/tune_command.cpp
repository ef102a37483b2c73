// pealab tune --controller TYPE [--budget N | --budget-per-dim B0] [--seed S | --seeds S1,S2,...]
//             [--stage V] [--scenarios ID...] [--max-ms-db DB] [--step-emax-weight W]
//             [--fix NAME=VALUE...] [--out FILE]: fair gain search under the Ms limit, prints a
// preset (with the convergence report of every seed, the measured margins of the best one and
// its value under both objectives; the preset is the best seed's).
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <optional>
#include <fstream>
#include <iostream>

#include "cli/commands.hpp"
#include "experiment/tuning.hpp"
#include "json/experiment_json.hpp"
#include "json/loop_json.hpp"
#include "json/suite_json.hpp"
#include "suite/suite_runner.hpp"

namespace pealab::cli {

namespace {
struct TuneOptions {
  std::string controller;
  int budget = 0;          // 0: from budget_per_dim, else kDefaultTuneBudget
  int budget_per_dim = 0;  // B0 of the fair rule budget = B0 x D
  std::uint64_t seed = 1;
  std::vector<std::uint64_t> seeds;  // empty: {seed}
  unsigned threads = 0;
  std::string out;
  std::string stage = "nominal";
  std::vector<std::string> scenarios;  // empty: the four sines
  std::string max_ms_db = "6";        // dB, or "none"
  double step_emax_weight = 0.0;
  std::vector<std::string> fix;       // NAME=VALUE
};

// --max-ms-db: a number of dB in [0, 100], or "none" (no probe, no limit).
std::optional<double> parse_ms_limit(const std::string& s) {
  if (s == "none") return INFINITY;
  char* end = nullptr;
  const double v = std::strtod(s.c_str(), &end);
  if (s.empty() || *end != '\0' || !std::isfinite(v) || v < 0.0 || v > 100.0) return std::nullopt;
  return v;
}

int run(const TuneOptions& o) {
  if (tuning_space(o.controller).empty()) {
    std::string allowed;  // every registered controller with a tuning space in its descriptor
    for (const auto& d : controller_registry())
      if (!d.tuning.empty()) allowed += (allowed.empty() ? "" : ", ") + std::string(d.type);
    std::cerr << "pealab tune: no tuning space for controller '" << o.controller << "' (allowed: " << allowed << ")\n";
    return kExitBadInput;
  }
  if (o.budget > 0 && o.budget_per_dim > 0) {
    std::cerr << "pealab tune: give --budget or --budget-per-dim, not both\n";
    return kExitBadInput;
  }
  TuningTarget target;
  target.scenarios = o.scenarios;
  target.stage = o.stage;
  const auto ms = parse_ms_limit(o.max_ms_db);
  if (!ms) {
    std::cerr << "pealab tune: --max-ms-db: expected a number of dB in [0, 100] or none, got '" << o.max_ms_db << "'\n";
    return kExitBadInput;
  }
  target.max_ms_db = *ms;
  target.step_emax_weight = o.step_emax_weight;
  for (const auto& f : o.fix) {
    const auto eq = f.find('=');
    char* end = nullptr;
    const double v = eq == std::string::npos ? NAN : std::strtod(f.c_str() + eq + 1, &end);
    if (eq == std::string::npos || eq == 0 || *end != '\0' || !std::isfinite(v)) {
      std::cerr << "pealab tune: --fix: expected NAME=VALUE (e.g. feedforward=0), got '" << f << "'\n";
      return kExitBadInput;
    }
    target.fixed.emplace_back(f.substr(0, eq), v);
  }
  try {
    base_params(o.controller, target);  // names and ranges of the fixed values
  } catch (const std::invalid_argument& e) {
    std::cerr << "pealab tune: --fix: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (searched_dims(o.controller, target).empty()) {
    std::cerr << "pealab tune: --fix leaves nothing to search\n";
    return kExitBadInput;
  }
  const int budget = o.budget_per_dim > 0 ? fair_budget(o.controller, o.budget_per_dim, target)
                                          : (o.budget > 0 ? o.budget : kDefaultTuneBudget);
  const std::vector<std::uint64_t> seeds = o.seeds.empty() ? std::vector<std::uint64_t>{o.seed} : o.seeds;
  const auto t0 = std::chrono::steady_clock::now();
  suite::MultiSeedTune m;
  try {
    m = suite::tune_seeds(o.controller, budget, seeds, o.threads, target, o.budget_per_dim, {},
                          [&](std::size_t i, const TuneResult& r) {
                            const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
                            std::cerr << "pealab tune: " << o.controller << " seed " << seeds[i] << ": cost " << r.cost
                                      << " after " << r.evaluations << " evaluations (" << s << " s so far)\n";
                          });
  } catch (const std::invalid_argument& e) {  // an unknown stage variant or scenario id, before any run
    std::cerr << "pealab tune: " << e.what() << "\n";
    return kExitBadInput;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto doc = json::tuned_preset_json(o.controller, m.best(), m.report, target);
  // What the chosen gains do: their loop on the tuning stage and both objectives' values.
  const auto ev = suite::evaluate_preset(o.controller, m.best().params, target, o.threads);
  doc["margins"] = ev.loop ? json::to_json(ev.loop->loop.margins) : nlohmann::json(nullptr);
  doc["objectives"] = {{"sines", json::finite_or_null(ev.cost_sines)},
                       {"sines_and_step", json::finite_or_null(ev.cost_with_step)}};
  std::cout << doc.dump(2) << "\n";
  if (!o.out.empty()) {
    std::ofstream f(o.out);
    f << doc.dump(2) << "\n";
    f.close();  // buffered output fails only here (e.g. a full disk)
    if (!f) {
      std::cerr << "pealab tune: cannot write '" << o.out << "'\n";
      return 1;
    }
  }
  std::cerr << "pealab tune: " << o.controller << " on stage " << o.stage << " ("
            << (o.scenarios.empty() ? std::string("the four sines") : std::to_string(o.scenarios.size()) + " scenarios")
            << "): best seed " << m.report.seeds[m.report.best].seed << " cost " << m.best().cost
            << " (Table 1: " << m.best().paper_cost << "), " << m.report.dims << " dims x budget " << budget
            << " x " << m.results.size() << " seeds, spread " << m.report.spread() << ", last-quarter gain <= "
            << m.report.worst_late_improvement() << ", Ms "
            << (ev.loop ? ev.loop->loop.margins.ms_db : NAN) << " dB, " << secs << " s\n";
  return 0;
}
}  // namespace

void add_tune_command(CLI::App& app) {
  auto opts = std::make_shared<TuneOptions>();
  auto* cmd = app.add_subcommand(
      "tune",
      "Search a controller's gains on the common objective (mean log10 e_rms over the paper's sines; saturation, "
      "chattering and divergence penalised): random search then Nelder-Mead; prints the preset JSON with the "
      "convergence report of every seed");
  cmd->add_option("--controller", opts->controller, "a controller type with a tuning space (GET /api/controllers: tuning)")->required();
  auto* budget = cmd->add_option("--budget", opts->budget,
                                 "objective evaluations per seed (each: the target's runs); default 600")
                     ->check(CLI::Range(2, 100000));
  cmd->add_option("--budget-per-dim", opts->budget_per_dim,
                  "fair budget: B0 evaluations per tuned dimension, budget = B0 x D (the rule of the committed presets)")
      ->check(CLI::Range(1, 10000))
      ->excludes(budget);
  auto* seed = cmd->add_option("--seed", opts->seed, "random seed (same seed and budget: same preset)")
                   ->check(CLI::NonNegativeNumber);
  cmd->add_option("--seeds", opts->seeds, "several seeds, e.g. 1,2,3: one search each, the preset is the best one's")
      ->delimiter(',')
      ->excludes(seed);
  cmd->add_option("--threads", opts->threads, "worker threads (0 = all cores)");
  cmd->add_option("--stage", opts->stage, "stage variant the candidates run on (nominal, perturbed, realistic, ...: experiment/stage_variants)");
  cmd->add_option("--scenarios", opts->scenarios,
                  "paper scenario ids the objective averages over (default: the four sines), e.g. sine_10hz hybrid_2+5hz");
  cmd->add_option("--max-ms-db", opts->max_ms_db,
                  "robustness limit: a candidate whose peak sensitivity Ms, measured by the loop probe, exceeds this many "
                  "dB is infeasible (default 6, i.e. Ms <= 2; none: no probe, no limit)");
  cmd->add_option("--step-emax-weight", opts->step_emax_weight,
                  "weight of the hybrid test's e_max after the input step in the objective, beside the scenarios' weight 1 "
                  "(default 0: the sines alone)")
      ->check(CLI::Range(0.0, 100.0));
  cmd->add_option("--fix", opts->fix,
                  "NAME=VALUE: hold a parameter at a value and leave it out of the search (e.g. feedforward=0 for the "
                  "paper's PID+DOB or ASMC); repeatable");
  cmd->add_option("--out", opts->out, "also write the preset to this file (e.g. server/presets/tuned/TYPE.json)");
  cmd->callback([opts] {
    const int rc = run(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli

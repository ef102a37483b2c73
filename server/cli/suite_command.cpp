// pealab suite paper [--gains paper|tuned|tuned_realistic|both|all] [--json] [--json-out FILE]: the paper's
// Table 2 and claims.
#include <algorithm>
#include <cctype>
#include <chrono>
#include <fstream>
#include <functional>
#include <cstdio>
#include <iostream>
#include <optional>
#include <sstream>

#include "cli/commands.hpp"
#include "control/controller.hpp"
#include "experiment/loop_probe.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/paper_suite.hpp"
#include "json/suite_json.hpp"
#include "presets/presets.hpp"
#include "suite/parallel.hpp"
#include "suite/suite_runner.hpp"

namespace pealab::cli {

namespace {
struct SuiteOptions {
  std::string gains = "all";
  bool json = false;
  std::string json_out;  // also write the JSON document here (one run gives the tables and their data)
  unsigned threads = 0;
};

std::string num(const char* f, double v) {
  if (!std::isfinite(v)) return "-";
  char b[48];
  std::snprintf(b, sizeof b, f, v);
  return b;
}

const SuiteRow* find(const SuiteReport& rep, Gains g, const SuiteColumn& c, std::string_view s, std::string_view v,
                     std::string_view window) {
  for (const auto& r : rep.rows)
    if (r.gains == g && r.controller == c.controller && r.feedforward == c.feedforward && r.scenario == s &&
        r.variant == v && r.window.id == window)
      return &r;
  return nullptr;
}

// Table 2's short column label of a paper scenario ("1 Hz", "Hybrid"), from core's scenario list.
std::string scenario_label(std::string_view id) {
  for (const auto& s : paper_scenarios())
    if (s.id == id) return s.label;
  return std::string(id);
}

// One stage variant's Table 2 analogue: measured and true errors side by side, the start-up,
// the measured loop margins. Nominal: open loop too, and the paper's number beside ours where
// the paper reports that reading (the hybrid e_max: after the step only). A row that sat at a
// DAC rail for more than 1 % of its window is marked "⚠" and never the row's best (bold).
void table(std::ostream& os, const SuiteReport& rep, Gains g, std::string_view variant) {
  const bool nominal = variant == kNominal;
  std::vector<SuiteColumn> cols;
  auto present = [&](const SuiteColumn& c) {
    return std::any_of(rep.rows.begin(), rep.rows.end(), [&](const SuiteRow& r) {
      return r.gains == g && r.controller == c.controller && r.feedforward == c.feedforward && r.variant == variant;
    });
  };
  if (nominal) cols.push_back({"open_loop", false});
  for (auto c : suite_controllers()) {
    cols.push_back({c, false});
    if (std::find(suite_feedforward_controllers().begin(), suite_feedforward_controllers().end(), c) !=
            suite_feedforward_controllers().end() && present({c, true}))
      cols.push_back({c, true});
  }
  for (auto c : suite_pealab_controllers())  // with tuned gains, where the set has their preset
    if (present({c, false})) cols.push_back({c, false});
  os << "| Errors | |";
  for (const auto& c : cols) os << ' ' << column_label(c.controller, c.feedforward) << " |";
  os << "\n|---|---|";
  for (std::size_t i = 0; i < cols.size(); ++i) os << "---|";
  os << "\n";
  // One line: `value` of each column's row; the best (lowest, `best`) of the rows that completed
  // without saturating is bold, open loop excepted.
  auto line = [&](const std::string& metric, std::string_view scen, const SuiteWindow& w,
                  const std::function<double(const SuiteRow&)>& value, const char* f, bool best,
                  double PaperNumbers::*pm = nullptr) {
    const bool windows = suite_windows(scen).size() > 1;  // name the window where a job has several
    os << "| " << metric << " | " << scenario_label(scen) << (windows ? ", " + w.label : std::string()) << " |";
    const bool paper_reading = nominal && w.id != kWholeWindow && pm;
    double lo = INFINITY;
    for (const auto& c : cols) {
      const SuiteRow* r = find(rep, g, c, scen, variant, w.id);
      if (best && r && c.controller != "open_loop" && r->status == RunStatus::kCompleted && !r->saturated())
        lo = std::min(lo, value(*r));
    }
    for (const auto& c : cols) {
      const SuiteRow* r = find(rep, g, c, scen, variant, w.id);
      std::string cell = !r ? "missing" : (r->status == RunStatus::kCompleted ? num(f, value(*r)) : to_string(r->status));
      if (r && r->status == RunStatus::kCompleted && best && c.controller != "open_loop" && !r->saturated() &&
          value(*r) == lo && std::isfinite(lo))
        cell = "**" + cell + "**";
      if (r && r->saturated()) cell += " ⚠";
      if (paper_reading && !c.feedforward)
        if (const auto p = paper_table2(c.controller, scen); p && std::isfinite((*p).*pm)) cell += " (" + num(f, (*p).*pm) + ")";
      os << ' ' << cell << " |";
    }
    os << "\n";
  };
  auto m = [](double Metrics::*f) { return [f](const SuiteRow& r) { return r.metrics.*f; }; };
  for (auto id : suite_sine_ids()) line("e_RL (%)", id, suite_windows(id).front(), m(&Metrics::e_rl), "%.4g", true, &PaperNumbers::e_rl);
  for (auto id : suite_sine_ids()) {
    line("e_rms (um)", id, suite_windows(id).front(), m(&Metrics::e_rms), "%.3g", true, &PaperNumbers::e_rms);
    line("e_rms true (um)", id, suite_windows(id).front(), m(&Metrics::e_rms_true), "%.3g", true);
  }
  for (const auto& w : suite_windows(kHybridId)) {
    line("e_max (um)", kHybridId, w, m(&Metrics::e_max), "%.3g", true, &PaperNumbers::e_max);
    line("e_max true (um)", kHybridId, w, m(&Metrics::e_max_true), "%.3g", true);
  }
  for (auto id : suite_sine_ids())
    line("start-up e_rms, 0-0.2 s (um)", id, suite_windows(id).front(), m(&Metrics::e_rms_transient), "%.3g", true);
  for (auto id : suite_sine_ids())
    line("within 2 e_max after (s)", id, suite_windows(id).front(), m(&Metrics::settling_time), "%.3g", true);
  const auto probe = suite_windows(kLoopProbeId).front();
  auto mg = [](double LoopMargins::*f) { return [f](const SuiteRow& r) { return r.margins.*f; }; };
  line("Ms (dB)", kLoopProbeId, probe, mg(&LoopMargins::ms_db), "%.3g", false);
  line("phase margin (deg)", kLoopProbeId, probe, mg(&LoopMargins::pm_deg), "%.3g", false);
  line("gain margin (dB)", kLoopProbeId, probe, mg(&LoopMargins::gm_db), "%.3g", false);
  line("crossover (Hz)", kLoopProbeId, probe, mg(&LoopMargins::f_crossover), "%.4g", false);
  // OLNN-STA: how often its super-twisting term is outside its boundary layer (else it is linear).
  std::string sta;
  for (auto id : suite_sine_ids())
    if (const SuiteRow* r = find(rep, g, {"olnn_sta", false}, id, variant, suite_windows(id).front().id))
      for (const auto& [k, v] : r->finals)
        if (k == "sta_outside_layer") sta += (sta.empty() ? "" : ", ") + scenario_label(id) + " " + num("%.2f %%", 100.0 * v);
  if (!sta.empty()) os << "\nOLNN-STA's |sigma| beyond its boundary layer phi (steady windows): " << sta << ".\n";
}

// How a tuned set was searched, from its presets' convergence reports (objective units: decades
// of e_rms): budget, seeds, the spread of their final costs and what the last quarter still gained.
void tuning_note(std::ostream& os, Gains g) {
  const Gains one[] = {g};
  const auto t = presets::tuning_json(one);
  if (!t.contains(to_string(g))) return;
  os << "Tuning on the " << gain_set(g).stage << " stage (objective in decades of e_rms):";
  std::vector<SuiteColumn> types;
  for (auto c : suite_controllers()) {
    types.push_back({c, false});
    types.push_back({c, true});
  }
  for (auto c : suite_pealab_controllers()) types.push_back({c, false});
  for (const auto& col : types) {
    const auto& per = t[to_string(g)];
    const std::string key = std::string(col.controller) + (col.feedforward ? "_ff" : "");
    if (!per.contains(key)) continue;
    const auto& d = per[key];
    os << ' ' << column_label(col.controller, col.feedforward) << ' ';
    if (d.contains("convergence")) {
      const auto& cv = d["convergence"];
      os << cv.value("budget", 0) << " evaluations (" << cv.value("dims", 0) << " dims x " << cv.value("budget_per_dim", 0)
         << ") x " << cv["seeds"].size() << " seeds, best seed " << cv.value("best_seed", 0) << " cost "
         << num("%.3f", d.value("cost", NAN)) << ", spread " << num("%.3f", cv.value("spread", NAN))
         << ", last-quarter gain <= " << num("%.3f", cv.value("worst_late_improvement", NAN));
      if (d.contains("margins") && d["margins"].is_object() && d["margins"].value("ms_db", nlohmann::json()).is_number())
        os << ", Ms " << num("%.2f", d["margins"]["ms_db"].get<double>()) << " dB";
      os << ";";
    } else if (d.contains("retuned") && d["retuned"] == false) {
      os << "the gains of " << column_label(col.controller, false) << ", feedforward "
         << num("%g", presets::tuned(col.controller, gain_set(g).stage, true).value_or(nlohmann::json::object())
                          .value("feedforward", NAN))
         << " added, not retuned;";
    } else {
      os << d.value("budget", 0) << " evaluations, one seed (no convergence report);";
    }
  }
  os << " OLNN-SMC with these gains is the paper's method at its best: the paper tunes its gains online after Table 1 "
        "(Sections 5.1.3, 6.2.2).\n\n";
}

void markdown(std::ostream& os, const SuiteReport& rep, const std::vector<Gains>& gains) {
  for (Gains g : gains) {
    os << "### Table 2 analogue, " << gain_set(g).title
       << "\n\nOurs, with the paper's number in parentheses. Sines: steady window (0.1 Hz: 20-30 s, others 4-5 s); "
          "hybrid: e_max over the whole run (0-5 s) and after the input step (2.5-5 s, the paper's reading).\n\n";
    tuning_note(os, g);
    table(os, rep, g, kNominal);
    for (const auto& v : stage_variants()) {
      if (v.id == kNominal) continue;
      os << "\n" << char(std::toupper(static_cast<unsigned char>(v.id[0]))) << v.id.substr(1) << " stage (" << v.summary
         << "), same gains:\n\n";
      table(os, rep, g, v.id);
    }
    os << "\n⚠: more than 1 % of the window at a DAC rail (the stage did not get the command; never the best). "
          "Bold: the row's lowest of the controllers that completed without saturating.\n";
    os << "\nClaims (" << to_string(g) << " gains):\n\n";
    int k = 1;
    for (const auto& c : rep.claims) {
      if (c.gains != g) continue;
      os << k++ << ". **" << (c.holds ? "holds" : "does not hold here") << "**"
         << (c.origin == ClaimOrigin::kPealab ? " (pealab's check)" : "") << " [" << c.variant << " stage]: " << c.text
         << ". " << c.evidence << ".\n";
    }
    os << "\n";
  }
}

int run(const SuiteOptions& o) {
  std::vector<std::string> left_out;
  const auto chosen = presets::gain_choice(o.gains, &left_out);
  for (const auto& id : left_out)
    std::cerr << "pealab suite paper: leaving out " << id << " (no committed presets for every controller)\n";
  if (!chosen) {
    std::cerr << "pealab suite paper: --gains must be one of";
    for (const auto& c : presets::gain_choices()) std::cerr << ' ' << c;
    std::cerr << "\n";
    return kExitBadInput;
  }
  const std::vector<Gains> gains = *chosen;
  std::vector<SuiteJob> jobs;
  try {
    jobs = paper_suite_jobs(gains, presets::tuned_lookup());
  } catch (const std::exception& e) {
    std::cerr << "pealab suite paper: " << e.what() << "\n";
    return kExitBadInput;
  }
  const auto t0 = std::chrono::steady_clock::now();
  const auto results = suite::run_suite_jobs(jobs, o.threads);
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  const SuiteReport rep = evaluate_paper_suite(jobs, results);
  if (o.json || !o.json_out.empty()) {
    auto doc = json::to_json(rep);
    doc["tuning"] = presets::tuning_json(gains);  // how each tuned set was searched, and how converged
    if (!o.json_out.empty()) {
      std::ofstream f(o.json_out, std::ios::binary | std::ios::trunc);
      f << doc.dump() << "\n";
      if (!f.flush()) {
        std::cerr << "pealab suite paper: cannot write --json-out " << o.json_out << "\n";
        return kExitBadInput;
      }
    }
    if (o.json) std::cout << doc.dump() << "\n";
  }
  if (!o.json) markdown(std::cout, rep, gains);
  std::cerr << "pealab suite paper: " << jobs.size() << " runs in " << num("%.2f", secs) << " s on "
            << suite::worker_count(o.threads) << " threads\n";
  return 0;
}
}  // namespace

void add_suite_command(CLI::App& app) {
  auto* suite = app.add_subcommand("suite", "Run a suite of experiments");
  suite->require_subcommand(1);
  auto opts = std::make_shared<SuiteOptions>();
  auto* paper = suite->add_subcommand(
      "paper", "The paper's comparison: Table 2 analogue (ours beside the paper's numbers) and its claims");
  paper->add_option("--gains", opts->gains,
                    "paper (Table 1), tuned (presets tuned on the nominal stage), tuned_realistic (on the realistic "
                    "stage), both (paper + tuned) or all (every set with committed presets; the default)")
      ->check(CLI::IsMember(presets::gain_choices()));
  paper->add_flag("--json", opts->json, "print {\"rows\": [...], \"claims\": [...]} instead of markdown");
  paper->add_option("--json-out", opts->json_out, "also write the JSON document (as --json prints it) to this file");
  paper->add_option("--threads", opts->threads, "worker threads (0 = all cores)");
  paper->callback([opts] {
    const int rc = run(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli

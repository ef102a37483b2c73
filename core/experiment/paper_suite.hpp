#pragma once
// The paper's comparison (Table 2 and the claims of Sections 6.1-6.3) as a job list and one
// evaluation, so the CLI (`pealab suite paper`) and the server (POST /api/suites/paper) compute
// the same rows and verdicts with the same code. Pure: running the jobs (threads, a run queue,
// a database) is the caller's business; run_suite_job() is the reference way to run one.
//
// Typical use:
//   auto jobs = paper_suite_jobs({Gains::kPaper, Gains::kTuned}, tuned_lookup);
//   std::vector<SuiteJobResult> results;            // same order as jobs
//   for (auto& j : jobs) results.push_back(run_suite_job(j));   // or in parallel, any order
//   SuiteReport report = evaluate_paper_suite(jobs, results);
#include <array>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "experiment/experiment.hpp"
#include "experiment/experiment_config.hpp"
#include "experiment/metrics.hpp"
#include "experiment/run_diagnostics.hpp"
#include "experiment/stage_variants.hpp"
#include "signal/loop_response.hpp"

namespace pealab {

/// Which gains a job uses: Table 1 as printed, or the presets written by `pealab tune` (the
/// best of several seeds at the fair budget) for a tuning stage.
enum class Gains { kPaper, kTuned, kTunedRealistic };

/// A gain set, declared once (gain_sets()): its id ("paper", "tuned", "tuned_realistic"), the
/// stage variant its presets were tuned on (empty for Table 1) and a heading for tables.
struct GainSet {
  Gains gains;
  std::string_view id;
  std::string_view stage;
  std::string_view title;
};
/// Every gain set, paper first.
std::span<const GainSet> gain_sets() noexcept;
/// The entry of `g` in gain_sets().
const GainSet& gain_set(Gains g) noexcept;
/// The gain set's id ("paper" / "tuned" / "tuned_realistic").
const char* to_string(Gains g) noexcept;
/// Parses a gain set id.
std::optional<Gains> parse_gains(std::string_view s) noexcept;

/// Variants of a job: a stage variant (experiment/stage_variants.hpp: nominal, perturbed, ...), or
/// the online identification experiment of Section 5.1.3 (claim 4).
inline constexpr std::string_view kIdentification = "identification";

/// One experiment of the suite. `config` is complete (controller type and params filled in) and
/// can be run by any runner (Experiment, or the server's run queue).
struct SuiteJob {
  std::string controller;  ///< "open_loop" | "pid_dob" | "asmc" | "olnn_smc" | pealab's
  std::string scenario;    ///< "sine_0.1hz" ... "hybrid_2+5hz", "ident_1hz" / "ident_1+20hz", "loop_probe"
  Gains gains = Gains::kPaper;
  /// A baseline (PID+DOB, ASMC) with its model-inverse feedforward (params' feedforward > 0):
  /// the two-degree-of-freedom form of the baseline, tuned with it.
  bool feedforward = false;
  std::string variant;     ///< a stage variant id (kNominal, kPerturbed, kRealistic) | kIdentification
  ExperimentConfig config;
  /// Identification only: the olnn_smc params (schema order) whose network learns from the
  /// open-loop run in `config` (the sliding mode is off, the network only observes).
  std::vector<double> learner_params;
};

/// Tuned params (schema order) of a controller type tuned on a stage variant (GainSet::stage),
/// with or without its feedforward (baselines), or nullopt when there is no preset.
using TunedParamsLookup = std::function<std::optional<std::vector<double>>(std::string_view type, std::string_view stage,
                                                                           bool feedforward)>;

/// The stage variant a job runs on: its variant, or `home` (the gain set's stage: nominal for
/// Table 1) for the identification runs.
std::string_view job_stage(std::string_view variant, std::string_view home = kNominal) noexcept;
/// The stage a gain set's claims are judged on: where its presets were tuned (nominal for Table 1).
std::string_view home_stage(Gains g) noexcept;

/// The suite for the given gain sets: per gain set, open loop + the compared controllers
/// (suite_controllers(), each baseline also with its feedforward, and pealab's with a preset) on
/// the five scenarios (nominal), the compared controllers on the five scenarios on every other
/// stage variant (stage_variants(): perturbed, realistic), the loop probe of every compared
/// controller on every stage (experiment/loop_probe: margins), and two identification runs on the
/// gain set's home stage (1 Hz as in the paper; 1 + 20 Hz). Throws std::invalid_argument if tuned
/// gains are asked for and a preset of the paper's three (without feedforward) is missing; a
/// missing feedforward or pealab preset leaves those jobs out.
std::vector<SuiteJob> paper_suite_jobs(std::span<const Gains> gains, const TunedParamsLookup& tuned);

/// Outcome of one job. `finals` holds named scalars the claims use (e.g. "sat_fraction",
/// "c_hat_ratio", "u_hat_fit", "k_s_hat"), the metrics of the job's further windows as
/// "<window id>_<metric>" (e.g. "after_step_e_max"), the run's diagnostics as "diag_<figure>"
/// (and "<window id>_diag_<figure>"), a probe job's margins as "margin_<name>" (e.g.
/// "margin_ms_db"), and OLNN-STA's share of samples outside its boundary layer
/// ("sta_outside_layer").
struct SuiteJobResult {
  RunStatus status = RunStatus::kCompleted;
  Metrics metrics;
  std::vector<std::pair<std::string, double>> finals;
  /// Value of a named final, or nullopt.
  std::optional<double> final_value(std::string_view name) const;
};

/// Runs one job to the end (single-threaded) and summarises it.
SuiteJobResult run_suite_job(const SuiteJob& job);
/// Summarises a job whose experiment (built from job.config) has been run by someone else.
SuiteJobResult summarize_suite_job(const SuiteJob& job, const Experiment& exp);

/// The metrics window of a suite row (s). A job's first window is its config's own (metrics.from,
/// metrics.to); the hybrid test adds the window after its input step, the paper's reading of
/// "the maximum transient errors" after the disturbance (Section 6.2.3).
struct SuiteWindow {
  std::string id;     ///< one of kSuiteWindowIds
  std::string label;  ///< e.g. "after the step, 2.5-5 s"
  double from = 0.0, to = 0.0;
};
inline constexpr std::string_view kSteadyWindow = "steady";          // sines
inline constexpr std::string_view kWholeWindow = "whole";            // hybrid, whole run
inline constexpr std::string_view kAfterStepWindow = "after_step";   // hybrid, after the input step
inline constexpr std::string_view kLastSecondWindow = "last_second"; // identification
inline constexpr std::string_view kProbeWindow = "probe";            // loop probe
/// Every window id a suite row can carry (the API document's enum is built from this list).
inline constexpr std::array<std::string_view, 5> kSuiteWindowIds = {kSteadyWindow, kWholeWindow, kAfterStepWindow,
                                                                    kLastSecondWindow, kProbeWindow};
/// The windows of a job's rows, from its scenario id alone (so the server, which rebuilds jobs
/// from stored descriptors, reports the same rows as the CLI). Empty for an unknown scenario.
std::vector<SuiteWindow> suite_windows(std::string_view scenario);

/// A row of the Table 2 analogue: one job's metrics over one window (the hybrid job has two).
struct SuiteRow {
  std::string controller, scenario, variant;
  std::string stage;  ///< the stage variant the job ran on (job_stage(variant))
  SuiteWindow window;
  std::size_t job = 0;  ///< index of the job (and of its result) the row comes from
  Gains gains = Gains::kPaper;
  bool feedforward = false;  ///< a baseline with its feedforward (SuiteJob::feedforward)
  RunStatus status = RunStatus::kCompleted;
  Metrics metrics;
  /// The run's diagnostics over the row's window (rails, chatter, ADC range; warnings by
  /// DiagnosticLimits): a row with `saturated()` is marked and never the best.
  RunDiagnostics diagnostics;
  LoopMargins margins;  ///< a loop_probe row's measured margins (NaN otherwise)
  std::vector<std::pair<std::string, double>> finals;
  /// More than DiagnosticLimits::rail_warn of the window at a DAC rail.
  bool saturated() const noexcept { return diagnostics.dac_rail_fraction > DiagnosticLimits{}.rail_warn; }
};

/// Whose claim a claim is: the paper's (Sections 6.1-6.3, abstract) or pealab's own check.
enum class ClaimOrigin { kPaper, kPealab };
/// "paper" / "pealab".
const char* to_string(ClaimOrigin o) noexcept;

/// One claim with its verdict for one gain set.
struct Claim {
  std::string id;    ///< "erl_below_5pct", "erms_83p5pct_below", "smallest_emax_hybrid", "c_hat_near_m_over_a", "ranking_robust", "ranking_realistic", ...
  std::string text;  ///< the claim, as we test it
  Gains gains = Gains::kPaper;
  std::string variant;  ///< the stage the claim is judged on (the gain set's home stage, or the other stage of a ranking check)
  bool holds = false;
  std::string evidence;  ///< the numbers behind the verdict
  ClaimOrigin origin = ClaimOrigin::kPaper;
};

struct SuiteReport {
  std::vector<SuiteRow> rows;  ///< in job order (a job with two windows gives two rows in a row)
  std::vector<Claim> claims;   ///< per gain set: the paper's four, then pealab's per-stage checks
};

/// Rows and claims from the jobs and their results (same length, same order).
SuiteReport evaluate_paper_suite(std::span<const SuiteJob> jobs, std::span<const SuiteJobResult> results);

/// Section 5.1.3's identification, replayed: an OnlineNeuralNetwork with the olnn_smc `params`
/// learns from measured positions `x` and applied inputs `u` (sample i's u is held until i + 1),
/// exactly as it would online (it only observes). Statistics over samples with from <= t < to.
struct IdentificationSummary {
  double c_hat = NAN;      ///< mean c_hat over the window (V s^2/um)
  double u_hat_fit = NAN;  ///< RMS(u_hat - u_f) / RMS variation of u_f (0 = perfect)
  double pe_c = NAN;       ///< share of xdd_f's energy outside span(Phi_f): 0 = c not excited
  bool finite = false;     ///< the weights stayed finite
};
IdentificationSummary identify_online(std::span<const double> params, double dt, std::span<const double> t,
                                      std::span<const double> x, std::span<const double> u, double from, double to);

/// The paper's Table 2 numbers for a controller and scenario (nullopt where the paper has none):
/// e_rl (%) and e_rms (um) for the sines, e_max (um) for the hybrid test (NaN where absent).
struct PaperNumbers {
  double e_rl = NAN, e_rms = NAN, e_max = NAN;
};
std::optional<PaperNumbers> paper_table2(std::string_view controller, std::string_view scenario) noexcept;

/// The four sine scenario ids and the hybrid id, in Table 2's order.
std::span<const std::string_view> suite_sine_ids() noexcept;
inline constexpr std::string_view kHybridId = "hybrid_2+5hz";
/// The three compared controllers in Table 2's order (open loop is listed separately).
std::span<const std::string_view> suite_controllers() noexcept;
/// The baselines the suite also runs with their feedforward (PID+DOB, ASMC).
std::span<const std::string_view> suite_feedforward_controllers() noexcept;
/// A column of the suite's tables: a controller, with or without its feedforward.
struct SuiteColumn {
  std::string_view controller;
  bool feedforward = false;
};
/// "PID+DOB", "PID+DOB + FF", ... (the registry's label, " + FF" for a feedforward column).
std::string column_label(std::string_view controller, bool feedforward);
/// pealab's controllers compared beside them with tuned gains (olnn_smc_v, olnn_sta): in a tuned
/// gain set's jobs when the set has their preset; outside the paper's claims.
std::span<const std::string_view> suite_pealab_controllers() noexcept;

}  // namespace pealab

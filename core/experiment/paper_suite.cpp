#include "experiment/paper_suite.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "control/olnn_smc.hpp"
#include "control/online_neural_network.hpp"
#include "experiment/loop_probe.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/tuning.hpp"

namespace pealab {

namespace {
constexpr std::array<std::string_view, 4> kSines{"sine_0.1hz", "sine_1hz", "sine_2hz", "sine_10hz"};
constexpr std::array<std::string_view, 3> kControllers{"pid_dob", "asmc", "olnn_smc"};
// The baselines that also run with their model-inverse feedforward (a two-degree-of-freedom
// loop): the comparison a reviewer asks for, since OLNN-SMC and OLNN-STA carry a learnt one.
constexpr std::array<std::string_view, 2> kFeedforwardControllers{"pid_dob", "asmc"};
// Compared beside them with tuned gains (they have no Table 1): the velocity-basis reading of
// eq. (7) and pealab's own controller. Not part of the paper's claims.
constexpr std::array<std::string_view, 2> kPealabControllers{"olnn_smc_v", "olnn_sta"};
constexpr std::array<std::string_view, 4> kSineLabels{"0.1 Hz", "1 Hz", "2 Hz", "10 Hz"};

// Claim thresholds, fixed before any result was looked at.
constexpr double kErlLimit = 5.0;          // % (claim 1, Section 6.2.1)
constexpr double kRmsReduction = 0.835;    // claim 2 (abstract)
constexpr double kCHatTolerance = 0.20;    // claim 4: |c_hat/(m/a) - 1| <= 20 %
constexpr double kIdentDuration = 10.0;    // s of the identification runs

std::string fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, f, v);
  return buf;
}
std::string nm(double um) { return std::isfinite(um) ? fmt("%.2f nm", um * 1e3) : std::string("n/a"); }

bool has_feedforward(std::string_view type) {
  return std::find(kFeedforwardControllers.begin(), kFeedforwardControllers.end(), type) != kFeedforwardControllers.end();
}

ExperimentConfig with_controller(ExperimentConfig c, std::string_view type, std::vector<double> params) {
  c.controller.type = std::string(type);
  c.controller.params = std::move(params);
  return c;
}

// Table 1 (with feedforward 1, the nominal model inverse, for a feedforward column), or the
// tuned preset; nullopt when a tuned preset is missing.
std::optional<std::vector<double>> find_params(std::string_view type, Gains g, const TunedParamsLookup& tuned, bool ff) {
  const ControllerInfo* info = find_controller(type);
  if (!info) throw std::invalid_argument("unknown controller '" + std::string(type) + "'");
  if (g == Gains::kPaper || type == "open_loop") {
    auto p = default_params(*info);
    if (ff) p[*find_param(info->schema, "feedforward")] = 1.0;
    return p;
  }
  auto p = tuned ? tuned(type, gain_set(g).stage, ff) : std::nullopt;
  if (p && p->size() != info->schema.size())
    throw std::invalid_argument("tuned preset for '" + std::string(type) + "' does not match its schema");
  return p;
}

std::vector<double> params_for(std::string_view type, Gains g, const TunedParamsLookup& tuned) {
  auto p = find_params(type, g, tuned, false);
  if (!p)
    throw std::invalid_argument("no " + std::string(gain_set(g).stage) + "-stage tuned preset for '" + std::string(type) +
                                "' (run server/examples/fair_tuning.sh)");
  return *p;
}

ExperimentConfig identification_config(bool multitone) {
  ExperimentConfig c;
  c.duration = kIdentDuration;
  c.settle = 1.0;
  c.reference.offset = 5.0;
  if (multitone) {
    // Two tones: xdd is no longer a function of x, so Psi = [xdd_f; Phi_f] is persistently
    // exciting in c (with one tone xdd = -w^2 (x - x0) and c trades off against W).
    // The second tone sits near the stage's resonance (28 Hz), where the inertia term c xdd is
    // not buried under the stiffness: there c is identifiable at all.
    c.name = "identification 1 + 20 Hz";
    c.scenario = "ident_1+20hz";
    c.reference.type = ReferenceConfig::Type::kMultisine;
    c.reference.tones = {{1.5, 1.0}, {0.3, 20.0}};
  } else {
    c.name = "identification 1 Hz";  // Section 6.1: "a sinusoidal wave (1 Hz)"
    c.scenario = "ident_1hz";
    c.reference.type = ReferenceConfig::Type::kSine;
    c.reference.amplitude = 2.0;
    c.reference.frequency = 1.0;
  }
  c.metrics.from = kIdentDuration - 1.0;
  c.metrics.to = kIdentDuration;
  c.controller.type = "open_loop";  // the harmonic drive: u = xd k/a, sliding mode off
  return c;
}

// What a row ranks by; a run that did not complete or sat at a DAC rail ranks last (a saturated
// row's figures are not the loop's).
double ranking_value(const SuiteRow& r) {
  if (r.status != RunStatus::kCompleted || r.saturated()) return INFINITY;
  return r.scenario == kHybridId ? r.metrics.e_max : r.metrics.e_rms;
}

std::string seconds(double from, double to) { return fmt("%g", from) + "-" + fmt("%g", to) + " s"; }

// The metric names of Metrics, as the finals of a further window spell them.
constexpr std::array<std::pair<const char*, double Metrics::*>, 12> kMetricFields{{
    {"e_rl", &Metrics::e_rl}, {"e_rms", &Metrics::e_rms}, {"e_max", &Metrics::e_max},
    {"u_rms", &Metrics::u_rms}, {"du_max", &Metrics::du_max}, {"stroke", &Metrics::stroke},
    {"e_rms_true", &Metrics::e_rms_true}, {"e_max_true", &Metrics::e_max_true}, {"e_rl_true", &Metrics::e_rl_true},
    {"e_max_run", &Metrics::e_max_run}, {"e_rms_transient", &Metrics::e_rms_transient},
    {"settling_time", &Metrics::settling_time}}};
// The diagnostics' figures, as finals spell them ("diag_<name>").
constexpr std::array<std::pair<const char*, double RunDiagnostics::*>, 5> kDiagFields{{
    {"dac_rail_fraction", &RunDiagnostics::dac_rail_fraction}, {"chatter_fraction", &RunDiagnostics::chatter_fraction},
    {"chatter_threshold", &RunDiagnostics::chatter_threshold}, {"du_max", &RunDiagnostics::du_max},
    {"adc_range_fraction", &RunDiagnostics::adc_range_fraction}}};
constexpr std::array<std::pair<const char*, double LoopMargins::*>, 7> kMarginFields{{
    {"gm_db", &LoopMargins::gm_db}, {"pm_deg", &LoopMargins::pm_deg}, {"ms_db", &LoopMargins::ms_db},
    {"mt_db", &LoopMargins::mt_db}, {"f_crossover", &LoopMargins::f_crossover}, {"f_ms", &LoopMargins::f_ms},
    {"f_gm", &LoopMargins::f_gm}}};

void add_diagnostics(std::vector<std::pair<std::string, double>>& finals, const std::string& prefix,
                     const RunDiagnostics& d) {
  for (const auto& [name, field] : kDiagFields) finals.emplace_back(prefix + "diag_" + name, d.*field);
  finals.emplace_back(prefix + "diag_samples", static_cast<double>(d.samples));
}

// The registry's label (one definition per controller).
std::string label(std::string_view type) {
  const ControllerInfo* info = find_controller(type);
  return info ? std::string(info->label) : std::string(type);
}
}  // namespace

namespace {
// The tuned sets are each the best of several seeds at the fair budget under the Ms limit
// (web/docs/guides/studies.md "Tuning"); for OLNN-SMC that is the paper's method at its best, as
// the paper tunes its gains online after Table 1 (Sections 5.1.3, 6.2.2).
constexpr std::array<GainSet, 3> kGainSets{{
    {Gains::kPaper, "paper", "", "paper gains (Table 1 as printed)"},
    {Gains::kTuned, "tuned", "nominal", "tuned gains (fair budget, best of the seeds, tuned on the nominal stage)"},
    {Gains::kTunedRealistic, "tuned_realistic", "realistic",
     "tuned gains (fair budget, best of the seeds, tuned on the realistic stage)"},
}};
}  // namespace

std::span<const GainSet> gain_sets() noexcept { return kGainSets; }

const GainSet& gain_set(Gains g) noexcept {
  for (const auto& s : kGainSets)
    if (s.gains == g) return s;
  return kGainSets[0];
}

const char* to_string(Gains g) noexcept { return gain_set(g).id.data(); }

const char* to_string(ClaimOrigin o) noexcept { return o == ClaimOrigin::kPaper ? "paper" : "pealab"; }

std::string_view home_stage(Gains g) noexcept {
  const auto s = gain_set(g).stage;
  return s.empty() ? kNominal : s;
}

std::string_view job_stage(std::string_view variant, std::string_view home) noexcept {
  return variant == kIdentification ? home : variant;
}

std::vector<SuiteWindow> suite_windows(std::string_view scenario) {
  if (scenario.rfind("ident_", 0) == 0)
    return {{std::string(kLastSecondWindow), "last second, " + seconds(kIdentDuration - 1.0, kIdentDuration), kIdentDuration - 1.0,
             kIdentDuration}};
  if (scenario == kLoopProbeId) {
    const auto c = loop_probe_config();
    return {{std::string(kProbeWindow), "loop probe, " + seconds(c.metrics.from, c.metrics.to), c.metrics.from, c.metrics.to}};
  }
  const auto sc = find_paper_scenario(scenario);
  if (!sc) return {};
  const ExperimentConfig& c = sc->config;
  const double to = std::isfinite(c.metrics.to) ? c.metrics.to : c.duration;
  if (c.disturbances.empty()) return {{std::string(kSteadyWindow), "steady, " + seconds(c.metrics.from, to), c.metrics.from, to}};
  const double step = c.disturbances.front().time;
  return {{std::string(kWholeWindow), "whole run, " + seconds(c.metrics.from, to), c.metrics.from, to},
          {std::string(kAfterStepWindow), "after the step, " + seconds(step, to), step, to}};
}

std::optional<Gains> parse_gains(std::string_view s) noexcept {
  for (const auto& g : kGainSets)
    if (g.id == s) return g.gains;
  return std::nullopt;
}

std::span<const std::string_view> suite_sine_ids() noexcept { return kSines; }
std::span<const std::string_view> suite_controllers() noexcept { return kControllers; }
std::span<const std::string_view> suite_feedforward_controllers() noexcept { return kFeedforwardControllers; }
std::span<const std::string_view> suite_pealab_controllers() noexcept { return kPealabControllers; }

std::string column_label(std::string_view controller, bool feedforward) {
  return label(controller) + (feedforward ? " + FF" : "");
}

std::vector<SuiteJob> paper_suite_jobs(std::span<const Gains> gains, const TunedParamsLookup& tuned) {
  std::vector<SuiteJob> jobs;
  const auto scenarios = paper_scenarios();
  for (Gains g : gains) {
    // The paper's three (each baseline also with its feedforward), and with tuned gains pealab's
    // controllers that have a preset for the set.
    struct Compared {
      std::string_view type;
      bool ff;
      std::vector<double> params;
    };
    std::vector<Compared> compared;
    for (std::string_view type : kControllers) {
      compared.push_back({type, false, params_for(type, g, tuned)});
      if (has_feedforward(type))
        if (auto p = find_params(type, g, tuned, true)) compared.push_back({type, true, std::move(*p)});
    }
    if (g != Gains::kPaper && tuned)
      for (std::string_view type : kPealabControllers)
        if (auto p = tuned(type, gain_set(g).stage, false)) compared.push_back({type, false, std::move(*p)});
    auto job = [&](std::string_view type, bool ff, const std::string& scen, std::string_view variant, ExperimentConfig c) {
      SuiteJob j{std::string(type), scen, g, ff, std::string(variant), std::move(c), {}};
      jobs.push_back(std::move(j));
    };
    const auto open_loop = params_for("open_loop", g, tuned);
    for (const auto& s : scenarios) job("open_loop", false, s.id, kNominal, with_controller(s.config, "open_loop", open_loop));
    for (const auto& c : compared)
      for (const auto& s : scenarios) job(c.type, c.ff, s.id, kNominal, with_controller(s.config, c.type, c.params));
    for (const auto& v : stage_variants()) {
      if (v.id == kNominal) continue;
      for (const auto& c : compared)
        for (const auto& s : scenarios) {
          auto cfg = with_controller(s.config, c.type, c.params);
          apply_stage_variant(cfg.backend, v.id);
          cfg.name += " (" + std::string(v.id) + " stage)";
          job(c.type, c.ff, s.id, v.id, std::move(cfg));
        }
    }
    // The loop of every compared controller on every stage (margins; a probe at the plant input).
    for (const auto& v : stage_variants())
      for (const auto& c : compared) {
        auto cfg = with_controller(loop_probe_config(), c.type, c.params);
        apply_stage_variant(cfg.backend, v.id);
        if (v.id != kNominal) cfg.name += " (" + std::string(v.id) + " stage)";
        job(c.type, c.ff, std::string(kLoopProbeId), v.id, std::move(cfg));
      }
    // Identification on the stage the gains were tuned for (their claims are judged there).
    const auto learner = params_for("olnn_smc", g, tuned);
    for (bool multi : {false, true}) {
      auto c = identification_config(multi);
      apply_stage_variant(c.backend, home_stage(g));
      jobs.push_back({"olnn_smc", c.scenario, g, false, std::string(kIdentification), c, learner});
    }
  }
  return jobs;
}

std::optional<double> SuiteJobResult::final_value(std::string_view name) const {
  for (const auto& [k, v] : finals)
    if (k == name) return v;
  return std::nullopt;
}

SuiteJobResult run_suite_job(const SuiteJob& job) {
  Experiment exp(job.config);
  exp.run();
  return summarize_suite_job(job, exp);
}

SuiteJobResult summarize_suite_job(const SuiteJob& job, const Experiment& exp) {
  SuiteJobResult r;
  r.status = exp.status();
  r.metrics = exp.metrics();
  const auto& tr = exp.trace();
  const auto t = tr.channel(0), y = tr.channel(2), u = tr.channel(4);
  const auto& plant = job.config.backend.plant;
  const double from = job.config.metrics.from, to = job.config.metrics.to;

  // Share of the metrics window the applied input sits at a DAC limit (saturation).
  const double u_lo = plant[PeaStage::kUMin], u_hi = plant[PeaStage::kUMax];
  const double tol = 1e-9 * (u_hi - u_lo);
  std::size_t n = 0, sat = 0;
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (t[i] < from || t[i] >= to) continue;
    ++n;
    if (u[i] <= u_lo + tol || u[i] >= u_hi - tol) ++sat;
  }
  r.finals.emplace_back("sat_fraction", n ? static_cast<double>(sat) / static_cast<double>(n) : 0.0);
  add_diagnostics(r.finals, "", exp.diagnostics());
  for (const char* name : {"c_hat", "k_s_hat"}) {
    const auto ch = tr.channel(std::string(name));
    if (!ch.empty()) r.finals.emplace_back(std::string(name) + "_end", ch.back());
  }
  // The further windows' metrics (the hybrid test: after the step), as finals: they travel with
  // the stored run like every final, so the server's evaluation reads what the worker computed.
  const auto windows = suite_windows(job.scenario);
  for (std::size_t w = 1; w < windows.size(); ++w) {
    const Metrics m = exp.metrics(windows[w].from, windows[w].to);
    for (const auto& [name, field] : kMetricFields) r.finals.emplace_back(windows[w].id + "_" + name, m.*field);
    r.finals.emplace_back(windows[w].id + "_samples", static_cast<double>(m.samples));
    add_diagnostics(r.finals, windows[w].id + "_", diagnose_run(t, u, y, plant, windows[w].from, windows[w].to));
  }
  // The loop probe: the measured margins.
  if (job.scenario == kLoopProbeId && r.status == RunStatus::kCompleted) {
    try {
      if (const auto a = exp.loop_response())
        for (const auto& [name, field] : kMarginFields) r.finals.emplace_back(std::string("margin_") + name, a->loop.margins.*field);
    } catch (const std::invalid_argument&) {
    }
  }
  // OLNN-STA: how often the super-twisting term acts at all (|sigma| beyond its boundary layer
  // phi, where sat(sigma/phi) = +-1; inside, the law is linear in sigma).
  if (job.controller == "olnn_sta" && !t.empty()) {
    const auto sigma = tr.channel(std::string("sigma"));
    const ControllerInfo* info = find_controller("olnn_sta");
    const auto phi_idx = info ? find_param(info->schema, "phi") : std::nullopt;
    if (!sigma.empty() && phi_idx && *phi_idx < job.config.controller.params.size()) {
      const double phi = job.config.controller.params[*phi_idx];
      std::size_t in = 0, out = 0;
      for (std::size_t i = 0; i < t.size() && i < sigma.size(); ++i) {
        if (t[i] < from || t[i] >= to) continue;
        ++in;
        out += std::abs(sigma[i]) > phi;
      }
      r.finals.emplace_back("sta_outside_layer", in ? static_cast<double>(out) / static_cast<double>(in) : NAN);
    }
  }

  if (job.variant == kIdentification && !t.empty()) {
    // Section 5.1.3: sliding mode off, harmonic drive, the network learns online from (x, u).
    const auto id = identify_online(job.learner_params, job.config.dt, t, y, u, from, to);
    const double c0 = plant[PeaStage::kM] / plant[PeaStage::kA];
    r.finals.emplace_back("c_hat_end", id.c_hat);
    r.finals.emplace_back("c_hat_ratio", id.c_hat / c0);
    r.finals.emplace_back("u_hat_fit", id.u_hat_fit);
    r.finals.emplace_back("pe_c", id.pe_c);
    r.finals.emplace_back("nn_finite", id.finite ? 1.0 : 0.0);
  }
  return r;
}

IdentificationSummary identify_online(std::span<const double> lp, double dt, std::span<const double> t,
                                      std::span<const double> y, std::span<const double> u, double from, double to) {
  IdentificationSummary s;
  if (t.empty() || lp.size() != OlnnSmc::kParamCount) return s;
  OnlineNeuralNetwork nn;
  nn.configure(lp[OlnnSmc::kGamma], lp[OlnnSmc::kMu], lp[OlnnSmc::kNu], lp[OlnnSmc::kRho], dt, lp[OlnnSmc::kAccelScale]);
  nn.reset(y[0], u[0], lp[OlnnSmc::kCHat0]);
  double c_sum = 0.0, e2 = 0.0, uf_sum = 0.0, uf2 = 0.0;
  std::size_t m = 0;
  OnlineNeuralNetwork::Mat G = OnlineNeuralNetwork::Mat::Zero();  // sum of Psi Psi^T, xdd in um/s^2
  const double scale = lp[OlnnSmc::kAccelScale];
  for (std::size_t i = 1; i < t.size(); ++i) {
    nn.step(y[i], u[i - 1]);
    if (t[i] < from || t[i] >= to) continue;
    ++m;
    c_sum += nn.c_hat();
    const double d = nn.u_hat() - nn.u_f();
    e2 += d * d;
    uf_sum += nn.u_f();
    uf2 += nn.u_f() * nn.u_f();
    auto psi = nn.psi();
    psi[0] /= scale;
    G.noalias() += psi * psi.transpose();
  }
  if (m == 0) return s;
  const double n = static_cast<double>(m);
  const double uf_var = uf2 / n - (uf_sum / n) * (uf_sum / n);
  s.c_hat = c_sum / n;
  s.u_hat_fit = uf_var > 0.0 ? std::sqrt(e2 / n / uf_var) : NAN;
  // Persistent excitation in the c direction: the part of xdd_f that no combination of the
  // basis can mimic (Schur complement of the Phi block of sum Psi Psi^T, pseudo-inverse).
  const Eigen::Matrix<double, 8, 8> Gpp = G.bottomRightCorner<8, 8>();
  const Eigen::Matrix<double, 8, 1> g = G.col(0).tail<8>();
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 8, 8>> es(Gpp);
  const auto& lam = es.eigenvalues();
  const Eigen::Matrix<double, 8, 1> gv = es.eigenvectors().transpose() * g;
  double explained = 0.0;
  for (int i = 0; i < 8; ++i)
    if (lam[i] > 1e-10 * lam.maxCoeff()) explained += gv[i] * gv[i] / lam[i];
  s.pe_c = G(0, 0) > 0.0 ? std::clamp(1.0 - explained / G(0, 0), 0.0, 1.0) : 0.0;
  s.finite = nn.finite();
  return s;
}

std::optional<PaperNumbers> paper_table2(std::string_view controller, std::string_view scenario) noexcept {
  // Table 2 of the paper: e_RL (%), e_rms (um) per sine; e_max (um) of the hybrid test.
  struct Col { std::string_view type; std::array<double, 4> erl, erms; double emax; };
  static constexpr std::array<Col, 4> kTable{{
      {"open_loop", {4.5121, 10.4547, 13.5094, 47.0483}, {0.0552, 0.1233, 0.1560, 0.6021}, NAN},
      {"pid_dob", {1.1937, 2.2484, 4.4370, 21.2557}, {0.0026, 0.0316, 0.0625, 0.2842}, 0.4277},
      {"asmc", {1.5898, 1.6171, 3.0169, 7.4933}, {0.0035, 0.0091, 0.0158, 0.0481}, 0.2687},
      {"olnn_smc", {0.2563, 1.0367, 0.9236, 1.8943}, {0.0004, 0.0015, 0.0018, 0.0074}, 0.0678},
  }};
  for (const auto& c : kTable) {
    if (c.type != controller) continue;
    for (std::size_t i = 0; i < kSines.size(); ++i)
      if (kSines[i] == scenario) return PaperNumbers{c.erl[i], c.erms[i], NAN};
    if (scenario == kHybridId) {
      if (std::isnan(c.emax)) return std::nullopt;
      return PaperNumbers{NAN, NAN, c.emax};
    }
  }
  return std::nullopt;
}

SuiteReport evaluate_paper_suite(std::span<const SuiteJob> jobs, std::span<const SuiteJobResult> results) {
  if (jobs.size() != results.size()) throw std::invalid_argument("jobs and results differ in length");
  SuiteReport rep;
  std::vector<Gains> gain_sets;
  for (std::size_t i = 0; i < jobs.size(); ++i) {
    const auto& j = jobs[i];
    const auto& res = results[i];
    auto windows = suite_windows(j.scenario);
    if (windows.empty()) windows.push_back({"config", "the run's metrics window", j.config.metrics.from, j.config.metrics.to});
    for (std::size_t w = 0; w < windows.size(); ++w) {
      SuiteRow r{j.controller, j.scenario, j.variant, std::string(job_stage(j.variant, home_stage(j.gains))), windows[w], i,
                 j.gains, j.feedforward, res.status, res.metrics, {}, {}, res.finals};
      const std::string prefix = w > 0 ? windows[w].id + "_" : "";
      if (w > 0) {  // a further window: its metrics are in the finals (summarize_suite_job)
        r.metrics = Metrics{};
        for (const auto& [name, field] : kMetricFields) r.metrics.*field = res.final_value(prefix + name).value_or(NAN);
        r.metrics.samples = static_cast<std::size_t>(res.final_value(prefix + "samples").value_or(0.0));
      }
      for (const auto& [name, field] : kDiagFields)
        r.diagnostics.*field = res.final_value(prefix + "diag_" + name).value_or(0.0);
      r.diagnostics.samples = static_cast<std::size_t>(res.final_value(prefix + "diag_samples").value_or(0.0));
      const DiagnosticLimits lim;
      if (r.diagnostics.dac_rail_fraction > lim.rail_warn) r.diagnostics.warnings.emplace_back("saturated");
      if (r.diagnostics.chatter_fraction > lim.chatter_warn) r.diagnostics.warnings.emplace_back("chattering");
      if (r.diagnostics.adc_range_fraction > lim.adc_warn) r.diagnostics.warnings.emplace_back("adc_range");
      for (const auto& [name, field] : kMarginFields)
        r.margins.*field = res.final_value(std::string("margin_") + name).value_or(NAN);
      rep.rows.push_back(std::move(r));
    }
    if (std::find(gain_sets.begin(), gain_sets.end(), j.gains) == gain_sets.end()) gain_sets.push_back(j.gains);
  }
  // The row of (gains, controller, feedforward, scenario, variant) over window `win` ("" = the job's first).
  auto row = [&](Gains g, std::string_view ctrl, bool ff, std::string_view scen, std::string_view var,
                 std::string_view win = "") -> const SuiteRow* {
    for (const auto& r : rep.rows)
      if (r.gains == g && r.controller == ctrl && r.feedforward == ff && r.scenario == scen && r.variant == var &&
          (win.empty() || r.window.id == win))
        return &r;
    return nullptr;
  };
  auto status_note = [](const SuiteRow* r) -> std::string {
    if (!r) return " (missing)";
    if (r->status != RunStatus::kCompleted) return std::string(" (") + to_string(r->status) + ")";
    return r->saturated() ? fmt(" (saturated %.0f %% of the window)", 100.0 * r->diagnostics.dac_rail_fraction) : "";
  };
  // Ranking rows: the hybrid test is ranked on its e_max after the step (the paper's reading).
  auto rank_row = [&](Gains g, std::string_view ctrl, bool ff, std::string_view scen, std::string_view var) {
    return row(g, ctrl, ff, scen, var, scen == kHybridId ? kAfterStepWindow : std::string_view{});
  };
  // The best baseline of a scenario: the lowest of PID+DOB and ASMC with and without their
  // feedforward (`with_ff`), among the rows that completed without sitting at a rail.
  struct Best {
    double value = INFINITY;
    std::string label = "no baseline";
  };
  auto best_baseline = [&](Gains g, std::string_view scen, std::string_view var, bool with_ff) {
    Best b;
    for (std::string_view type : {std::string_view("pid_dob"), std::string_view("asmc")})
      for (bool ff : {false, true}) {
        if (ff && !with_ff) continue;
        const SuiteRow* r = rank_row(g, type, ff, scen, var);
        const double v = r ? ranking_value(*r) : INFINITY;
        if (v < b.value) b = {v, column_label(type, ff)};
      }
    return b;
  };
  auto pct = [](double v, double best) {
    const double red = 1.0 - v / best;
    return std::isfinite(red) ? fmt("%+.1f %%", -100.0 * red) : std::string("n/a");
  };

  for (Gains g : gain_sets) {
    const std::string home(home_stage(g));
    const std::string on = " (on the " + home + " stage)";
    // (1) OLNN-SMC e_RL under 5 % at every frequency (Section 6.2.1).
    {
      Claim c{"erl_below_5pct", "OLNN-SMC keeps e_RL under 5 % at 0.1, 1, 2 and 10 Hz (Section 6.2.1)" + on, g, home,
              true, ""};
      for (std::size_t i = 0; i < kSines.size(); ++i) {
        const SuiteRow* r = row(g, "olnn_smc", false, kSines[i], home);
        const double v = r && r->status == RunStatus::kCompleted ? r->metrics.e_rl : INFINITY;
        c.holds = c.holds && v < kErlLimit;
        const auto p = paper_table2("olnn_smc", kSines[i]);
        c.evidence += std::string(i ? "; " : "") + std::string(kSineLabels[i]) + " " + fmt("%.3g %%", v) +
                      status_note(r) + fmt(" (paper %.4g %%)", p->e_rl);
      }
      rep.claims.push_back(std::move(c));
    }
    // (2) OLNN-SMC e_rms at least 83.5 % below the best baseline at every frequency (abstract),
    // the baselines with their feedforward included; the best without it beside.
    {
      Claim c{"erms_83p5pct_below",
              "OLNN-SMC e_rms is at least 83.5 % below the best of PID+DOB and ASMC, with or without their "
              "feedforward, at every frequency (abstract)" + on,
              g, home, true, ""};
      for (std::size_t i = 0; i < kSines.size(); ++i) {
        const SuiteRow* o = row(g, "olnn_smc", false, kSines[i], home);
        const double vo = o ? ranking_value(*o) : INFINITY;
        const Best b = best_baseline(g, kSines[i], home, true), b0 = best_baseline(g, kSines[i], home, false);
        c.holds = c.holds && std::isfinite(vo) && 1.0 - vo / b.value >= kRmsReduction;
        c.evidence += std::string(i ? "; " : "") + std::string(kSineLabels[i]) + ": OLNN-SMC " + nm(vo) + status_note(o) +
                      " vs " + b.label + " " + nm(b.value) + ", " + pct(vo, b.value) + " (without feedforward: " +
                      b0.label + " " + nm(b0.value) + ", " + pct(vo, b0.value) + ")";
      }
      rep.claims.push_back(std::move(c));
    }
    // (3) Smallest e_max in the disturbance test (Section 6.2.3): judged after the step, the
    // paper's "maximum transient errors" after the disturbance; the whole run (which includes
    // OLNN-SMC's start-up, conceded by the paper in Section 6.2.2) is shown beside it.
    {
      Claim c{"smallest_emax_hybrid",
              "OLNN-SMC has the smallest e_max after the input step at 2.5 s in the hybrid 2+5 Hz test, the baselines' "
              "feedforward included (Section 6.2.3; the whole run 0-5 s shown beside)" + on,
              g, home, true, ""};
      double vo = INFINITY;
      std::string after, whole;
      for (std::string_view type : kControllers)
        for (bool ff : {false, true}) {
          if (ff && !has_feedforward(type)) continue;
          const SuiteRow* r = row(g, type, ff, kHybridId, home, kAfterStepWindow);
          const SuiteRow* w = row(g, type, ff, kHybridId, home, kWholeWindow);
          if (ff && !r) continue;  // no feedforward preset in this set
          const double v = r ? ranking_value(*r) : INFINITY;
          if (type == "olnn_smc") vo = v;
          const auto p = paper_table2(type, kHybridId);
          after += std::string(after.empty() ? "" : "; ") + column_label(type, ff) + " " + nm(r ? r->metrics.e_max : NAN) +
                   status_note(r) + (p && !ff && home == kNominal ? fmt(" (paper %.1f nm)", p->e_max * 1e3) : std::string());
          whole += std::string(whole.empty() ? "" : "; ") + column_label(type, ff) + " " + nm(w ? w->metrics.e_max : NAN) +
                   status_note(w);
        }
      for (std::string_view type : kControllers)
        for (bool ff : {false, true}) {
          if (type == "olnn_smc" || (ff && !has_feedforward(type))) continue;
          const SuiteRow* r = row(g, type, ff, kHybridId, home, kAfterStepWindow);
          if (ff && !r) continue;
          c.holds = c.holds && std::isfinite(vo) && vo < (r ? ranking_value(*r) : INFINITY);
        }
      const auto wins = suite_windows(kHybridId);
      c.evidence = wins[1].label + ": " + after + "; " + wins[0].label + ": " + whole;
      rep.claims.push_back(std::move(c));
    }
    // (4) c_hat converges near m/a in the identification experiment (Section 6.1, Fig. 4).
    {
      Claim c{"c_hat_near_m_over_a",
              "In the online identification (sliding mode off, 1 Hz harmonic drive, Section 6.1) c_hat converges "
              "within 20 % of m/a" + on,
              g, home, false, ""};
      const SuiteRow* one = row(g, "olnn_smc", false, "ident_1hz", kIdentification);
      const SuiteRow* two = row(g, "olnn_smc", false, "ident_1+20hz", kIdentification);
      auto fin = [](const SuiteRow* r, std::string_view name) -> double {
        if (!r) return NAN;
        for (const auto& [k, v] : r->finals)
          if (k == name) return v;
        return NAN;
      };
      const double ratio = fin(one, "c_hat_ratio");
      c.holds = std::isfinite(ratio) && std::abs(ratio - 1.0) <= kCHatTolerance;
      c.evidence = "1 Hz: c_hat/(m/a) = " + fmt("%.3g", ratio) + ", u_hat fit " + fmt("%.3g", fin(one, "u_hat_fit")) +
                   ", xdd_f outside span(Phi_f) " + fmt("%.2g", fin(one, "pe_c")) +
                   "; 1 + 20 Hz: c_hat/(m/a) = " + fmt("%.3g", fin(two, "c_hat_ratio")) + ", u_hat fit " +
                   fmt("%.3g", fin(two, "u_hat_fit")) + ", xdd_f outside span(Phi_f) " + fmt("%.2g", fin(two, "pe_c")) +
                   " (fit: RMS(u_hat - u_f)/RMS variation of u_f over the last second; the xdd_f share outside "
                   "span(Phi_f) is 0 when c is not excited, and counts ADC noise too)";
      rep.claims.push_back(std::move(c));
    }
    // pealab's robustness checks, one per stage other than the home stage: the same gains, no
    // retuning, keep the home ranking of the paper's three in every scenario. Not the paper's:
    // it runs no perturbed stage (its Section 6.3 only argues robustness).
    for (const auto& var : stage_variants()) {
      if (var.id == home) continue;
      const std::string id = var.id == kPerturbed ? "ranking_robust" : "ranking_" + std::string(var.id);
      std::string names;
      for (std::size_t k = 0; k < kControllers.size(); ++k)
        names += std::string(k == 0 ? "" : k + 1 == kControllers.size() ? " and " : ", ") + label(kControllers[k]);
      Claim c{id,
              "pealab's robustness check, not a claim of the paper (which runs no such stage): with the same gains "
              "on the " + std::string(var.id) + " stage (" + std::string(var.summary) +
                  ") every scenario keeps its " + home + "-stage ranking of " + names +
                  " (e_rms; hybrid: e_max after the step; a saturated run ranks last)",
              g, std::string(var.id), true, "", ClaimOrigin::kPealab};
      std::vector<std::string_view> scen(kSines.begin(), kSines.end());
      scen.push_back(kHybridId);
      for (std::size_t i = 0; i < scen.size(); ++i) {
        auto order = [&](std::string_view v) {
          std::vector<std::pair<double, std::string_view>> vals;
          for (std::string_view type : kControllers) {
            const SuiteRow* r = rank_row(g, type, false, scen[i], v);
            vals.emplace_back(r ? ranking_value(*r) : INFINITY, type);
          }
          std::stable_sort(vals.begin(), vals.end(), [](auto& a, auto& b) { return a.first < b.first; });
          std::string s;
          for (std::size_t k = 0; k < vals.size(); ++k) s += std::string(k ? " < " : "") + label(vals[k].second);
          return s;
        };
        const std::string nom = order(home), other = order(var.id);
        c.holds = c.holds && nom == other;
        c.evidence += std::string(i ? "; " : "") + std::string(i < 4 ? kSineLabels[i] : "hybrid") + ": " + other +
                      (nom == other ? " (as on the " + home + " stage)" : " (" + home + ": " + nom + ")");
      }
      rep.claims.push_back(std::move(c));
    }
    // pealab's checks of its own controllers: against the best baseline, feedforward included.
    for (std::string_view type : kPealabControllers) {
      if (!row(g, type, false, kSines[0], home)) continue;
      Claim c{"below_best_baseline_" + std::string(type),
              "pealab's check of its own controller, not a claim of the paper: " + label(type) +
                  " has a lower e_rms than the best of PID+DOB and ASMC with or without their feedforward at every "
                  "sine, and a lower e_max after the hybrid test's step" + on,
              g, home, true, "", ClaimOrigin::kPealab};
      std::vector<std::string_view> scen(kSines.begin(), kSines.end());
      scen.push_back(kHybridId);
      for (std::size_t i = 0; i < scen.size(); ++i) {
        const SuiteRow* r = rank_row(g, type, false, scen[i], home);
        const double v = r ? ranking_value(*r) : INFINITY;
        const Best b = best_baseline(g, scen[i], home, true);
        c.holds = c.holds && v < b.value;
        c.evidence += std::string(i ? "; " : "") + std::string(i < 4 ? kSineLabels[i] : "hybrid after the step") + ": " +
                      label(type) + " " + nm(v) + status_note(r) + " vs " + b.label + " " + nm(b.value) + ", " +
                      pct(v, b.value);
      }
      rep.claims.push_back(std::move(c));
    }
    // pealab's robustness limit: every compared controller's measured Ms on the home stage.
    {
      Claim c{"ms_within_limit",
              "pealab's check, not a claim of the paper: every compared controller's peak sensitivity Ms, measured by "
              "the loop probe, is within " + fmt("%g", kDefaultMaxMsDb) + " dB (Ms <= 2)" + on,
              g, home, true, "", ClaimOrigin::kPealab};
      for (const auto& r : rep.rows) {
        if (r.gains != g || r.scenario != kLoopProbeId || r.variant != home) continue;
        const double ms = r.margins.ms_db;
        c.holds = c.holds && ms <= kDefaultMaxMsDb;
        c.evidence += std::string(c.evidence.empty() ? "" : "; ") + column_label(r.controller, r.feedforward) + " " +
                      (std::isfinite(ms) ? fmt("%.2f dB", ms) : std::string("not measured")) + status_note(&r);
      }
      if (c.evidence.empty()) {
        c.holds = false;
        c.evidence = "no loop probe rows";
      }
      rep.claims.push_back(std::move(c));
    }
  }
  return rep;
}

}  // namespace pealab

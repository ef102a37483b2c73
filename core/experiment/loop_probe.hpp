#pragma once
// The standard loop measurement: the stage held at mid-stroke (xd = 5 um) while a bin-synchronous
// multisine probe at the plant input excites every bin of a 0.2 s period from 5 Hz to 2.4 kHz
// (Schroeder phases, 20 mV rms in all), analysed over the ten whole periods after the first
// 0.2 s (experiment/probe). Tuning costs each candidate's peak sensitivity Ms from it (a
// candidate above the limit is infeasible), the suite measures every controller's margins with
// it, and a preset carries the margins of its gains on its tuning stage.
//
// Why these numbers: the period's 5 Hz grid resolves the sensitivity peak of these loops (their
// crossovers lie at 50 Hz - 1 kHz) and the realistic stage's 1 kHz mode (its -3 dB width is
// 2 zeta f = 40 Hz: eight bins); 20 mV rms is ~130 DAC codes, far above the DAC's quantisation
// and small next to the 0..10 V range, so the loop stays near its operating point; the first
// period is left out as the probe's start-up transient.
#include <optional>
#include <span>
#include <string_view>

#include "experiment/experiment_config.hpp"
#include "experiment/experiment.hpp"

namespace pealab {

/// The scenario id of the loop measurement (a run's `scenario` tag, the suite's job id).
inline constexpr std::string_view kLoopProbeId = "loop_probe";

/// The probe run's config with controller open_loop (the caller sets type and params) on the
/// default (nominal) simulated stage (apply_stage_variant for another).
ExperimentConfig loop_probe_config();

/// The probe of loop_probe_config(): a periodic multisine at u of `rms` V over every bin of
/// `period` s from the first bin to `f_max` Hz, Schroeder phases (low crest factor).
ExcitationConfig multisine_probe(double period, double f_max, double rms, ExcitationConfig::At at);

/// Ms of a finished probe run (dB), +inf when the run did not complete or measured nothing.
double probe_ms_db(const Experiment& exp);

/// Runs the probe with controller `type` and `params` on a stage variant and returns the measured
/// loop, or nullopt when the run did not complete (it diverged). Throws std::invalid_argument for
/// an unknown type or stage.
std::optional<ProbeAnalysis> probe_loop(std::string_view type, std::span<const double> params, std::string_view stage);

}  // namespace pealab

#pragma once
// Each subcommand of build/pealab registers itself on the CLI11 app; main.cpp only wires them.
#include <CLI/CLI.hpp>

namespace pealab::cli {

void add_run_command(CLI::App& app);
void add_serve_command(CLI::App& app);
void add_suite_command(CLI::App& app);
void add_tune_command(CLI::App& app);
void add_bench_command(CLI::App& app);
void add_plantd_command(CLI::App& app);
/// `pealab bench realtime`, a subcommand of bench.
void add_bench_realtime_command(CLI::App& bench);
void add_study_command(CLI::App& app);

/// Evaluations `pealab tune` spends by default (the committed presets use this budget).
inline constexpr int kDefaultTuneBudget = 600;

/// Exit code for a bad config or bad arguments.
inline constexpr int kExitBadInput = 2;

}  // namespace pealab::cli

// build/pealab: one binary, one subcommand per task. Each subcommand lives in cli/.
#include <CLI/CLI.hpp>
#include <exception>
#include <iostream>

#include "cli/commands.hpp"

int main(int argc, char** argv) {
  CLI::App app{"pealab: precision motion control of piezoelectric stages (OLNN-SMC and baselines)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", PEALAB_VERSION);
  pealab::cli::add_run_command(app);
  pealab::cli::add_serve_command(app);
  pealab::cli::add_suite_command(app);
  pealab::cli::add_tune_command(app);
  pealab::cli::add_bench_command(app);
  pealab::cli::add_plantd_command(app);
  pealab::cli::add_study_command(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return (e.get_exit_code() != 0 && dynamic_cast<const CLI::RuntimeError*>(&e) == nullptr)
               ? pealab::cli::kExitBadInput
               : rc;
  } catch (const std::exception& e) {  // what a command did not catch itself: a message, never an abort
    std::cerr << "pealab: " << e.what() << "\n";
    return 1;
  }
  return 0;
}

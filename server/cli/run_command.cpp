// pealab run CONFIG.json [--trace out.csv]: one experiment, headless; prints one JSON object.
#include <filesystem>
#include <memory>
#include <fstream>
#include <iostream>
#include <sstream>

#include "cli/commands.hpp"
#include "experiment/experiment.hpp"
#include "experiment/config_warnings.hpp"
#include "experiment/run_diagnostics.hpp"
#include "json/diagnostics_json.hpp"
#include "json/experiment_json.hpp"
#include "json/trace_csv.hpp"
#include "plugins/plugin_loader.hpp"
#include "json/json_body.hpp"
#include "presets/builtin_lookup.hpp"

namespace pealab::cli {

namespace {
struct RunOptions {
  std::string config;
  std::string trace;
  std::vector<std::string> plugins;
};

std::string read_all(const std::string& path) {
  if (path == "-") {
    std::ostringstream os;
    os << std::cin.rdbuf();
    return os.str();
  }
  std::error_code ec;  // a looping symlink is "cannot read", not an abort
  if (std::filesystem::is_directory(path, ec)) throw json::ConfigError("", "'" + path + "' is a directory, not a config file");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw json::ConfigError("", "cannot read config file '" + path + "'");
  std::ostringstream os;
  os << in.rdbuf();
  return os.str();
}

int run(const RunOptions& o) {
  try {
    for (const auto& p : o.plugins) plugins::load_plugin(p);
  } catch (const plugins::PluginError& e) {
    std::cerr << "pealab run: " << e.what() << "\n";
    return kExitBadInput;
  }
  ExperimentConfig cfg;
  try {
    nlohmann::json doc;
    try {
      doc = json::parse_body(read_all(o.config));
    } catch (const nlohmann::json::exception& e) {  // number overflow (1e999)
      throw json::ConfigError("", std::string("invalid JSON: ") + e.what());
    }
    json::resolve_preset(doc, presets::builtin_lookup());  // controller.preset: the built-in gain sets
    cfg = json::parse_experiment(doc);
  } catch (const json::ConfigError& e) {
    std::cerr << "pealab run: bad config: " << e.what() << "\n";
    return kExitBadInput;
  }
  // Open the trace file before running, so a bad path costs no run.
  std::ofstream trace_file;
  if (!o.trace.empty()) {
    trace_file.open(o.trace);
    if (!trace_file) {
      std::cerr << "pealab run: cannot write trace file '" << o.trace << "'\n";
      return kExitBadInput;
    }
  }
  std::unique_ptr<Experiment> built;
  try {
    built = std::make_unique<Experiment>(cfg);
  } catch (const std::exception& e) {  // e.g. a plugin controller that throws in reset
    std::cout << nlohmann::json{{"name", cfg.name}, {"status", "failed"}, {"reason", e.what()}, {"steps", 0}}.dump() << "\n";
    return 1;
  }
  Experiment& exp = *built;
  exp.run();
  const char* fault = exp.controller().fault();
  // The same metrics and diagnostics the server stores with a run (rails, chattering, ADC ends).
  const nlohmann::json metrics = json::result_metrics(exp);
  nlohmann::json out = {{"name", cfg.name},
                        {"status", fault ? "failed" : to_string(exp.status())},
                        {"metrics", metrics},
                        {"steps", exp.steps_done()}};
  // Warnings a valid config may still deserve (Nyquist, stroke, sensor range), on stderr.
  for (const auto& w : config_warnings(cfg)) std::cerr << "pealab run: warning: " << w.field << ": " << w.message << "\n";
  if (fault) out["reason"] = fault;  // a plugin threw in step: exit status 1 below
  else if (exp.status() == RunStatus::kDiverged) out["reason"] = exp.divergence_reason();
  if (const auto* info = find_controller(cfg.controller.type); info && !info->plugin_file.empty()) {
    out["plugin_file"] = info->plugin_file;
    out["plugin_sha256"] = info->plugin_sha256;
  }
  std::cout << out.dump() << "\n";
  if (trace_file.is_open()) {
    const auto& tr = exp.trace();
    std::vector<std::span<const double>> cols;
    for (std::size_t i = 0; i < tr.channels().size(); ++i) cols.push_back(tr.channel(i));
    json::write_csv(trace_file, tr.channels(), cols);
    trace_file.close();  // buffered output fails only here (e.g. a full disk)
    if (!trace_file) {
      std::cerr << "pealab run: error writing trace file '" << o.trace << "'\n";
      return 1;
    }
  }
  return fault ? 1 : 0;
}
}  // namespace

void add_run_command(CLI::App& app) {
  auto opts = std::make_shared<RunOptions>();
  auto* cmd = app.add_subcommand("run", "Run one experiment headless and print its status and metrics as JSON");
  cmd->add_option("config", opts->config, "experiment JSON file ('-' for stdin)")->required();
  cmd->add_option("--trace", opts->trace, "write every recorded channel to this CSV file (header row, t in s)");
  // One file per --plugin (repeatable), so `--plugin a.so config.json` keeps the config positional.
  cmd->add_option("--plugin", opts->plugins, "load a controller plugin (.so) first (repeatable; trusted code)")
      ->allow_extra_args(false);
  cmd->callback([opts] {
    const int rc = run(*opts);
    if (rc != 0) throw CLI::RuntimeError(rc);
  });
}

}  // namespace pealab::cli

// Placeholder until the server lands: runs the paper's scenarios in open loop.
#include <cstdio>
#include <iostream>

#include "cli/commands.hpp"
#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"

namespace pealab::cli {

void add_serve_command(CLI::App& app) {
  auto* cmd = app.add_subcommand("serve", "Start the lab server (not yet: runs the paper scenarios in open loop)");
  static std::string listen = "127.0.0.1:8080", db = "data/pealab.db";
  cmd->add_option("--listen", listen, "address:port to listen on");
  cmd->add_option("--db", db, "SQLite database file");
  cmd->callback([] {
    std::cout << "| scenario | e_RL (%) | e_rms (um) | e_max (um) |\n|---|---|---|---|\n";
    for (const auto& s : paper_scenarios()) {
      Experiment e(s.config);
      e.run();
      const auto m = e.metrics();
      std::printf("| %s | %.3f | %.4f | %.4f |\n", s.id.c_str(), m.e_rl, m.e_rms, m.e_max);
    }
    std::cout << "\nThe HTTP server comes with the server issue; this is the open-loop baseline.\n";
  });
}

}  // namespace pealab::cli

// The step loop's traces, bit for bit, against digests recorded with the build before the step
// loop's last speed-up: a faster loop must leave every sample of every channel unchanged.
//
// Each case is one built-in controller with its default (paper) gains on one of the paper's
// scenarios, on the nominal stage and on the realistic one (sensor noise, a transport delay and a
// structural mode), with a settle phase. The digest is XXH64 over the XXH64 of every channel.
// The transcendentals come from the C library (exp, expm1, log1p, tanh), so the digests hold for
// this build's libm on this kind of CPU and without -DPEALAB_FMA=ON (which rounds differently
// by design); run with PEALAB_PRINT_GOLDEN=1 to print the table for a new platform.
#include <gtest/gtest.h>

#include <cinttypes>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

#include "db/trace_codec.hpp"
#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/stage_variants.hpp"

namespace pealab {
namespace {

struct Golden {
  const char* scenario;
  const char* controller;
  bool realistic;
  std::uint64_t digest;
  std::int64_t steps;
};

// Recorded with commit 1c0cd89's step loop (merged with main), Release, PEALAB_FMA off; PID+DOB's
// and ASMC's re-recorded when they gained the u_ff channel (feedforward off by default: the digest
// over their other channels was checked to be the recorded one, so no sample of those moved).
constexpr Golden kGolden[] = {
#include "step_loop_golden.inc"
};

ExperimentConfig config_of(const Golden& g) {
  auto s = find_paper_scenario(g.scenario);
  if (!s) throw std::runtime_error(std::string("no scenario ") + g.scenario);
  ExperimentConfig cfg = s->config;
  cfg.duration = std::min(cfg.duration, 3.0);  // 15,000 steps: the hybrid's step at 2.5 s included
  cfg.settle = 0.05;
  cfg.controller.type = g.controller;
  cfg.controller.params.clear();  // the type's default preset
  if (g.realistic) {
    apply_stage_variant(cfg.backend, kRealistic);
    cfg.backend.noise_std = 0.003;
    cfg.seed = 7;
  }
  return cfg;
}

std::uint64_t trace_digest(const Experiment& e) {
  const auto& tr = e.trace();
  std::vector<std::uint64_t> per_channel;
  for (std::size_t i = 0; i < tr.channels().size(); ++i) per_channel.push_back(db::trace_codec::digest(tr.channel(i)));
  return db::trace_codec::xxh64(std::as_bytes(std::span<const std::uint64_t>(per_channel)));
}

TEST(StepLoopGolden, EveryTraceIsTheRecordedOneBitForBit) {
#if defined(__FMA__)
  GTEST_SKIP() << "built with FMA (-DPEALAB_FMA=ON): the digests are those of the default build, which does not fuse";
#endif
  const bool print = std::getenv("PEALAB_PRINT_GOLDEN") != nullptr;
  for (const Golden& g : kGolden) {
    Experiment e(config_of(g));
    e.run();
    const std::uint64_t d = trace_digest(e);
    if (print)
      std::printf("    {\"%s\", \"%s\", %s, 0x%016" PRIx64 "ull, %lld},\n", g.scenario, g.controller,
                  g.realistic ? "true" : "false", d, static_cast<long long>(e.steps_done()));
    EXPECT_EQ(e.steps_done(), g.steps) << g.scenario << " " << g.controller << (g.realistic ? " realistic" : "");
    EXPECT_EQ(d, g.digest) << g.scenario << " " << g.controller << (g.realistic ? " realistic" : "")
                           << ": the trace is no longer the recorded one";
  }
}

}  // namespace
}  // namespace pealab

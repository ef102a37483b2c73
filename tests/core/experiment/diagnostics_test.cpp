// Run diagnostics (DAC rails, chattering, ADC ends), submission warnings (Nyquist, stroke,
// sensor range) and the paper-scenario match that keeps scenario tags honest.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>
#include <vector>

#include "experiment/config_warnings.hpp"
#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"
#include "experiment/run_diagnostics.hpp"

namespace pealab {
namespace {

TEST(RunDiagnostics, CountsRailsChatterAndAdcEndsInTheWindowOnly) {
  const auto p = PeaStage::default_params();  // u in [0, 10] V, x in [0, 20] um
  std::vector<double> t, u, x;
  for (int i = 0; i < 100; ++i) {
    t.push_back(i * 0.01);
    // Alternating 0 V / 10 V in the second half: rail to rail, every step is a chatter step.
    u.push_back(i < 50 ? 5.0 : (i % 2 ? 10.0 : 0.0));
    x.push_back(i == 10 ? 20.0 : 5.0);
  }
  const auto whole = diagnose_run(t, u, x, p, 0.0, 1.0);
  EXPECT_EQ(whole.samples, 100u);
  EXPECT_DOUBLE_EQ(whole.dac_rail_fraction, 0.5);
  EXPECT_DOUBLE_EQ(whole.du_max, 10.0);
  EXPECT_DOUBLE_EQ(whole.chatter_threshold, 1.0);
  EXPECT_NEAR(whole.chatter_fraction, 50.0 / 99.0, 1e-12);
  EXPECT_DOUBLE_EQ(whole.adc_range_fraction, 0.01);
  EXPECT_EQ(whole.warnings, (std::vector<std::string>{"saturated", "chattering", "adc_range"}));
  // The calm first half [0, 0.5): no warning at all.
  const auto calm = diagnose_run(t, u, x, p, 0.2, 0.5);
  EXPECT_EQ(calm.samples, 30u);
  EXPECT_EQ(calm.dac_rail_fraction, 0.0);
  EXPECT_EQ(calm.chatter_fraction, 0.0);
  EXPECT_TRUE(calm.warnings.empty());
  EXPECT_EQ(diagnose_run(t, u, x, p, 5.0, 6.0).samples, 0u);
}

TEST(RunDiagnostics, OpenLoopPaperScenarioIsClean) {
  const auto s = *find_paper_scenario("sine_1hz");
  Experiment e(s.config);
  ASSERT_EQ(e.run(), RunStatus::kCompleted);
  const auto& tr = e.trace();
  const auto d = diagnose_run(tr.channel(0), tr.channel(4), tr.channel(2), s.config.backend.plant,
                              s.config.metrics.from, s.config.metrics.to);
  EXPECT_EQ(d.samples, 5000u);
  EXPECT_TRUE(d.warnings.empty()) << d.warnings.size();
  EXPECT_LT(d.du_max, 0.1);
}

TEST(ConfigWarnings, NyquistStrokeAndSensorRange) {
  auto c = find_paper_scenario("sine_10hz")->config;
  EXPECT_TRUE(config_warnings(c).empty());
  c.reference.frequency = 3000.0;  // dt = 0.2 ms: Nyquist 2500 Hz
  auto w = config_warnings(c);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].code, "nyquist");
  EXPECT_EQ(w[0].field, "reference.frequency");
  EXPECT_NE(w[0].message.find("2500 Hz"), std::string::npos) << w[0].message;
  c.reference.frequency = 1.0;
  c.reference.offset = 19.5;  // 17.5 .. 21.5 um: past the 20 um sensor and the stroke
  w = config_warnings(c);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0].code, "stroke");
  EXPECT_EQ(w[1].code, "sensor_range");
  EXPECT_EQ(w[1].field, "reference.amplitude");
  auto h = find_paper_scenario("hybrid_2+5hz")->config;
  h.reference.tones[1].frequency = 2600.0;
  w = config_warnings(h);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].field, "reference.tones[1].frequency");
  c = find_paper_scenario("sine_10hz")->config;
  c.backend.resonance.freq_hz = 1000.0;  // the realistic stage's mode: below Nyquist, no warning
  EXPECT_TRUE(config_warnings(c).empty());
  c.backend.resonance.freq_hz = 4000.0;
  w = config_warnings(c);
  ASSERT_EQ(w.size(), 1u);
  EXPECT_EQ(w[0].field, "backend.resonance.freq_hz");
}

// Every code a warning carries is one the list declares (the API document's enum is that list).
TEST(ConfigWarnings, EveryCodeIsDeclared) {
  std::vector<ExperimentConfig> configs;
  auto c = find_paper_scenario("sine_10hz")->config;
  c.reference.frequency = 3000.0;  // nyquist
  configs.push_back(c);
  c = find_paper_scenario("sine_10hz")->config;
  c.reference.offset = 19.5;  // stroke, sensor_range
  configs.push_back(c);
  c = find_paper_scenario("sine_10hz")->config;
  c.reference.frequency = 0.1;  // a 10 s period against the paper's metrics window: short_window
  configs.push_back(c);
  std::set<std::string> seen;
  for (const auto& cfg : configs)
    for (const auto& w : config_warnings(cfg)) {
      seen.insert(w.code);
      EXPECT_NE(std::find(kConfigWarningCodes.begin(), kConfigWarningCodes.end(), w.code), kConfigWarningCodes.end())
          << w.code;
    }
  EXPECT_EQ(seen.size(), kConfigWarningCodes.size()) << "a declared code no config above gives";
}

TEST(PaperScenarioMatch, EditedConfigDepartsNamingTheField) {
  for (const auto& s : paper_scenarios()) {
    EXPECT_EQ(scenario_departure(s.config, s), "") << s.id;
    EXPECT_EQ(matching_paper_scenario(s.config), s.id);
  }
  const auto s10 = *find_paper_scenario("sine_10hz");
  auto c = s10.config;
  c.controller.type = "asmc";                       // free: controller, plant, seed
  c.backend.plant[PeaStage::kK] *= 1.1;
  c.seed = 7;
  EXPECT_EQ(scenario_departure(c, s10), "");
  c.reference.frequency = 5.0;                      // the stale-tag case of issue 10
  EXPECT_EQ(scenario_departure(c, s10), "reference.frequency");
  EXPECT_EQ(matching_paper_scenario(c), "");
  c = s10.config;
  c.metrics.to = 4.0;
  EXPECT_EQ(scenario_departure(c, s10), "metrics.to");
  c = find_paper_scenario("hybrid_2+5hz")->config;
  c.disturbances.clear();
  EXPECT_EQ(scenario_departure(c, *find_paper_scenario("hybrid_2+5hz")), "disturbances");
  EXPECT_FALSE(find_paper_scenario("sine_3hz"));
}

}  // namespace
}  // namespace pealab

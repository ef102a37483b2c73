// Every registered controller: schema defaults validate, internals match their names, a step is
// finite; a diverging gain set ends the run as `diverged`.
#include <gtest/gtest.h>

#include <cmath>
#include <set>
#include <string>

#include "control/controller.hpp"
#include "control/olnn_smc.hpp"
#include "control/asmc.hpp"
#include "experiment/experiment.hpp"
#include "experiment/paper_scenarios.hpp"

namespace pealab {
namespace {

TEST(ControllerRegistry, HasThePapersControllers) {
  for (const char* t : {"open_loop", "pid_dob", "asmc", "olnn_smc"}) EXPECT_NE(find_controller(t), nullptr) << t;
}

TEST(ControllerRegistry, EverySchemasDefaultsValidate) {
  for (const auto& info : controller_registry()) {
    std::set<std::string> names;
    for (const auto& s : info.schema) {
      EXPECT_TRUE(param_in_range(s, s.default_value)) << info.type << "." << s.name;
      EXPECT_LE(s.min, s.max) << info.type << "." << s.name;
      EXPECT_FALSE(s.help.empty()) << info.type << "." << s.name;
      EXPECT_TRUE(names.insert(std::string(s.name)).second) << "duplicate " << s.name;
    }
    auto c = info.create(default_params(info));
    EXPECT_EQ(c->type(), info.type);
    c->reset(2e-4, 4.76);
    const double u = c->step({0.0, 5.0}, {5.0, 0.0, 0.0});
    EXPECT_TRUE(std::isfinite(u)) << info.type;
    EXPECT_EQ(c->internals().size(), info.signals.size()) << info.type;
    ASSERT_EQ(c->internal_names().size(), info.signals.size()) << info.type;
    for (std::size_t i = 0; i < info.signals.size(); ++i) EXPECT_EQ(c->internal_names()[i], info.signals[i].name);
    for (std::size_t i = 0; i < info.schema.size(); ++i) EXPECT_TRUE(c->set_param(i, info.schema[i].default_value));
    EXPECT_FALSE(c->set_param(0, NAN));
    EXPECT_FALSE(c->set_param(info.schema.size(), 0.0));
  }
}

TEST(ControllerRegistry, OlnnSmcInternalsAreTheIssuesNames) {
  const auto* info = find_controller("olnn_smc");
  std::set<std::string> names;
  for (const auto& s : info->signals) names.insert(std::string(s.name));
  for (const char* n : {"u_nn", "u_smc", "k_s_hat", "c_hat", "w_hat_1", "w_hat_8", "sigma"}) EXPECT_TRUE(names.count(n)) << n;
}

ExperimentConfig sine_1hz(const char* type, std::vector<double> params) {
  ExperimentConfig c;
  for (auto& s : paper_scenarios())
    if (s.id == "sine_1hz") c = s.config;
  c.duration = 1.0;
  c.controller.type = type;
  c.controller.params = std::move(params);
  return c;
}

TEST(ControllerRegistry, DivergingGainsEndTheRunAsDiverged) {
  {  // OLNN-SMC: rho dt = 20 makes the Euler step of eq. (17) unstable
    auto p = default_params(*find_controller("olnn_smc"));
    p[OlnnSmc::kRho] = 1e5;
    Experiment e(sine_1hz("olnn_smc", p));
    EXPECT_EQ(e.run(), RunStatus::kDiverged);
    EXPECT_LT(e.steps_done(), e.total_steps());
  }
  {  // ASMC: an unbounded adaptation rate with a boundary layer it never enters: K_s runs away
    auto p = default_params(*find_controller("asmc"));
    p[Asmc::kKsRate] = 1e9;
    p[Asmc::kEpsilon] = 1e-9;
    Experiment e(sine_1hz("asmc", p));
    EXPECT_EQ(e.run(), RunStatus::kDiverged);
    EXPECT_LT(e.steps_done(), e.total_steps());
  }
  {  // the Table 1 sets stay bounded
    for (const char* t : {"pid_dob", "asmc", "olnn_smc"}) {
      Experiment e(sine_1hz(t, default_params(*find_controller(t))));
      EXPECT_EQ(e.run(), RunStatus::kCompleted) << t;
    }
  }
}

}  // namespace
}  // namespace pealab

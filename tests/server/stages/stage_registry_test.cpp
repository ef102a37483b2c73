// The stages file: every bad field is an error naming its path and range; unknown fields,
// duplicate names and inconsistent limits are refused. And the registry's one-run-per-stage rule.
#include "stages/stage_registry.hpp"

#include <gtest/gtest.h>

#include "json/experiment_json.hpp"

namespace pealab::stages {
namespace {

using nlohmann::json;

const json kFile = json::parse(R"({"stages": [
  {"name": "bench-1", "backend": "udp", "address": "127.0.0.1:9750",
   "calibration": {"dac": {"bits": 16, "v_min": 0, "v_max": 10}, "adc": {"bits": 16, "v_min": 0, "v_max": 15},
                   "um_per_v": 1.0, "offset_um": 0.0},
   "safety": {"u_min": 0, "u_max": 10, "max_slew": 2000, "x_min": -1, "x_max": 16, "safe_u": 0, "ramp_time": 0.1}},
  {"name": "daq-1", "backend": "comedi", "device": "/dev/comedi0", "ao_channel": 0, "ai_channel": 1,
   "ai_range": 0, "ai_aref": "diff",
   "safety": {"u_min": 0, "u_max": 10, "max_slew": 1000, "x_min": 0, "x_max": 15, "safe_u": 0.5, "ramp_time": 0.2,
              "max_lost": 2}}]})");

// The error of the file after a change at a JSON pointer ("" when it parses).
std::string error_after(const std::string& pointer, const json& value, bool erase = false) {
  json j = kFile;
  if (erase) j[json::json_pointer(pointer).parent_pointer()].erase(json::json_pointer(pointer).back());
  else j[json::json_pointer(pointer)] = value;
  try {
    parse_stages(j);
  } catch (const pealab::json::ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(StageRegistry, ParsesTheWorkedExample) {
  const auto s = parse_stages(kFile);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "bench-1");
  EXPECT_EQ(s[0].backend, "udp");
  EXPECT_EQ(s[0].udp.address, "127.0.0.1:9750");
  EXPECT_EQ(s[0].safety.max_slew, 2000);
  EXPECT_EQ(s[0].safety.max_lost, 5);  // default
  EXPECT_EQ(s[0].calibration.adc.v_max, 15);
  EXPECT_EQ(s[1].backend, "comedi");
  EXPECT_EQ(s[1].comedi.device, "/dev/comedi0");
  EXPECT_EQ(s[1].comedi.ai_channel, 1);
  EXPECT_EQ(s[1].comedi.ai_aref, "diff");
  EXPECT_EQ(s[1].safety.safe_u, 0.5);
  EXPECT_EQ(s[1].safety.max_lost, 2);
}

TEST(StageRegistry, BadFieldsNameTheirPathAndRange) {
  EXPECT_EQ(error_after("/stages/0/safety/u_max", 12),
            "stages[0].safety.u_max: 12 is out of range; allowed [0, 10] V (the DAC's range)");
  EXPECT_EQ(error_after("/stages/0/safety/u_max", "ten"),
            "stages[0].safety.u_max: expected a number in [0, 10] V (the DAC's range), got \"ten\"");
  EXPECT_EQ(error_after("/stages/0/safety/safe_u", 11),
            "stages[0].safety.safe_u: 11 is out of range; allowed [0, 10] V (inside [u_min, u_max])");
  EXPECT_EQ(error_after("/stages/1/safety/x_max", -3), "stages[1].safety.x_max: must be greater than x_min (0 um)");
  EXPECT_EQ(error_after("/stages/0/safety/x_min", nullptr, true).rfind("stages[0].safety.x_min: required", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/safety", nullptr, true).rfind("stages[0].safety: required", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/safety/max_lost", 0),
            "stages[0].safety.max_lost: expected an integer in [1, 10000], got 0");
  EXPECT_EQ(error_after("/stages/0/address", "localhost").rfind("stages[0].address: expected HOST:PORT", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/address", "127.0.0.1:70000").rfind("stages[0].address: expected HOST:PORT", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/backend", "serial"), "stages[0].backend: unknown backend \"serial\" (allowed: udp, comedi)");
  EXPECT_EQ(error_after("/stages/1/ai_aref", "floating"),
            "stages[1].ai_aref: expected ground, common, diff or other, got \"floating\"");
  EXPECT_EQ(error_after("/stages/1/device", "comedi0"), "stages[1].device: expected an absolute device path, e.g. /dev/comedi0");
  EXPECT_EQ(error_after("/stages/0/calibration/dac/v_max", -1),
            "stages[0].calibration.dac.v_max: must be greater than v_min (0 V)");
  EXPECT_EQ(error_after("/stages/0/name", "bench 1").rfind("stages[0].name: expected 1 to 64 characters", 0), 0u);
}

TEST(StageRegistry, UnknownFieldsAreRefused) {
  EXPECT_EQ(error_after("/stages/0/safety/u_maxx", 3).rfind("stages[0].safety.u_maxx: unknown field (allowed: u_min", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/device", "/dev/comedi0").rfind("stages[0].device: unknown field", 0), 0u);
  EXPECT_EQ(error_after("/stages/1/address", "127.0.0.1:1").rfind("stages[1].address: unknown field", 0), 0u);
  EXPECT_EQ(error_after("/extra", 1).rfind("extra: unknown field (allowed: stages)", 0), 0u);
}

TEST(StageRegistry, DuplicateNamesAndEmptyListsAreRefused) {
  EXPECT_EQ(error_after("/stages/1/name", "bench-1"),
            "stages[1].name: duplicate stage name \"bench-1\" (also stages[0])");
  EXPECT_EQ(error_after("/stages", json::array()).rfind("stages: expected an array of 1 to 64", 0), 0u);
}

TEST(StageRegistry, ARampFasterThanMaxSlewIsRefused) {
  // 10 V in 1 ms would need 10000 V/s, above max_slew 2000 V/s.
  EXPECT_EQ(error_after("/stages/0/safety/ramp_time", 0.001).rfind("stages[0].safety.ramp_time: 0.001 s is too short", 0), 0u);
}

TEST(StageRegistry, OneRunPerStage) {
  StageRegistry reg(parse_stages(kFile));
  EXPECT_EQ(reg.names(), (std::vector<std::string>{"bench-1", "daq-1"}));
  EXPECT_FALSE(reg.claim("bench-1", 0));
  reg.set_holder("bench-1", 7);
  auto busy = reg.claim("bench-1", 0);
  ASSERT_TRUE(busy);
  EXPECT_EQ(busy->stage, "bench-1");
  EXPECT_EQ(busy->run_id, 7);
  EXPECT_FALSE(reg.claim("daq-1", 8));  // another stage is free
  reg.release("bench-1", 3);            // not the holder: nothing happens
  EXPECT_TRUE(reg.claim("bench-1", 0));
  reg.release("bench-1", 7);
  EXPECT_FALSE(reg.claim("bench-1", 9));
  const json j = reg.to_json();
  EXPECT_EQ(j["stages"][0]["run_id"], 9);
  EXPECT_EQ(j["stages"][0]["safety"]["u_max"], 10.0);
  EXPECT_EQ(j["stages"][0]["link"], "idle");
  EXPECT_TRUE(j["stages"][0]["last_contact"].is_null());
  EXPECT_EQ(j["stages"][1]["device"], "/dev/comedi0");
}

}  // namespace
}  // namespace pealab::stages

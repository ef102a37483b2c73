// The stages file: every bad field is an error naming its path and range; unknown fields (by
// each backend's field table), duplicate names, inconsistent limits and a window that could never
// trip are refused. And the registry's one-run-per-stage rule and its e-stop latch state.
#include "stages/stage_registry.hpp"

#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "json/experiment_json.hpp"
#include "stages/stage_backend.hpp"

namespace pealab::stages {
namespace {

using nlohmann::json;

const json kFile = json::parse(R"({"stages": [
  {"name": "bench-1", "backend": "udp", "address": "127.0.0.1:9750",
   "calibration": {"dac": {"bits": 16, "v_min": 0, "v_max": 10}, "adc": {"bits": 16, "v_min": 0, "v_max": 15},
                   "um_per_v": 1.0, "offset_um": 0.0},
   "safety": {"u_min": 0, "u_max": 10, "max_slew": 2000, "x_min": -1, "x_max": 14.5, "safe_u": 0, "ramp_time": 0.1}},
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

// A backend's settings as its descriptor shows them (the stages file's names).
json settings(const StageConfig& s) { return find_stage_backend(s.backend)->to_json(*s.settings); }

TEST(StageRegistry, ParsesTheWorkedExample) {
  const auto s = parse_stages(kFile);
  ASSERT_EQ(s.size(), 2u);
  EXPECT_EQ(s[0].name, "bench-1");
  EXPECT_EQ(s[0].backend, "udp");
  EXPECT_EQ(settings(s[0])["address"], "127.0.0.1:9750");
  EXPECT_TRUE(settings(s[0])["reply_timeout"].is_null());
  EXPECT_EQ(s[0].safety.max_slew, 2000);
  EXPECT_EQ(s[0].safety.max_lost, 5);     // default
  EXPECT_EQ(s[0].safety.min_dt, 100e-6);  // default
  EXPECT_EQ(s[0].calibration.adc.v_max, 15);
  EXPECT_EQ(s[1].backend, "comedi");
  EXPECT_EQ(settings(s[1])["device"], "/dev/comedi0");
  EXPECT_EQ(settings(s[1])["ai_channel"], 1);
  EXPECT_EQ(settings(s[1])["ao_subdevice"], -1);  // default
  EXPECT_EQ(settings(s[1])["ai_aref"], "diff");
  EXPECT_EQ(s[1].safety.safe_u, 0.5);
  EXPECT_EQ(s[1].safety.max_lost, 2);
}

// [x_min, x_max] over everything the ADC can say never trips (a sensor pinned at its rail reads
// in range): refused, naming both fields and the measurable range.
TEST(StageRegistry, AWindowCoveringTheWholeMeasurableRangeIsRefused) {
  EXPECT_EQ(error_after("/stages/0/safety/x_max", 16),
            "stages[0].safety.x_min: -1 um with stages[0].safety.x_max 16 um covers the whole measurable range "
            "[0, 15] um of calibration.adc (0 to 15 V at 1 um/V), so it could never trip; allowed: x_min above 0 um "
            "or x_max below 15 um");
  EXPECT_EQ(error_after("/stages/0/safety/x_max", 15).rfind("stages[0].safety.x_min: -1 um with stages[0].safety.x_max 15 um covers", 0), 0u);
  EXPECT_EQ(error_after("/stages/0/safety/x_max", 14.999), "");  // one side can still trip
  EXPECT_EQ(error_after("/stages/0/calibration/um_per_v", -1.0), "") << "measurable [-15, 0] um: x_min -1 trips";
}

TEST(StageRegistry, MinDtIsTheAdminsWithARange) {
  EXPECT_EQ(parse_stages([] {
              json j = kFile;
              j["stages"][0]["safety"]["min_dt"] = 0.001;
              return j;
            }())[0].safety.min_dt, 0.001);
  EXPECT_EQ(error_after("/stages/0/safety/min_dt", 0), "stages[0].safety.min_dt: 0 is out of range; allowed [1e-06, 1] s");
}

TEST(StageRegistry, EveryBackendIsListedWithItsSettingsTable) {
  EXPECT_TRUE(stage_backend_errors().empty());
  const json b = stage_backends_json();
  ASSERT_GE(b.size(), 1u);
  std::vector<std::string> names;
  for (const auto& x : b) names.push_back(x["name"]);
  EXPECT_TRUE(std::is_sorted(names.begin(), names.end()));
  const auto udp = std::find(names.begin(), names.end(), "udp");
  ASSERT_NE(udp, names.end());
  const json& u = b[static_cast<std::size_t>(udp - names.begin())];
  EXPECT_EQ(u["settings"][0]["name"], "address");
  EXPECT_EQ(u["settings"][0]["required"], true);
  EXPECT_EQ(u["settings"][1]["name"], "reply_timeout");
  EXPECT_EQ(u["settings"][1]["unit"], "s");
  EXPECT_EQ(u["settings"][1]["maximum"], 1.0);
  EXPECT_FALSE(u["settings"][1].contains("default"));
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
  EXPECT_EQ(error_after("/stages/0/backend", "serial"), "stages[0].backend: unknown backend \"serial\" (allowed: comedi, udp)");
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

TEST(StageRegistry, ATruncatedFileNamesTheFieldOnceAndTheFile) {
  const std::string path = ::testing::TempDir() + "stages_truncated.json";
  {
    std::ofstream f(path);
    f << R"({"stages": [{"name": "bench-1", "backend")";
  }
  try {
    load_stages_file(path);
    ADD_FAILURE() << "a truncated file parsed";
  } catch (const pealab::json::ConfigError& e) {
    const std::string msg = e.what();
    EXPECT_EQ(e.field(), "stages[0].backend");
    EXPECT_EQ(msg.rfind("stages[0].backend: invalid JSON in '" + path + "': invalid JSON at byte 42", 0), 0u) << msg;
    EXPECT_EQ(msg.find("stages[0]", 1), std::string::npos) << "the field is named twice: " << msg;
  }
  std::remove(path.c_str());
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
  EXPECT_EQ(j["stages"][0]["estop"], json({{"latched", false}}));
  EXPECT_TRUE(j["stages"][0]["held"].is_null());
  EXPECT_EQ(j["stages"][0]["measurable_range"], json({0.0, 15.0}));
  reg.set_latch("daq-1", {true, "2026-01-01T00:00:00.000Z", "emergency stop", "POST /api/estop"});
  EXPECT_EQ(reg.to_json()["stages"][1]["estop"],
            json({{"latched", true}, {"at", "2026-01-01T00:00:00.000Z"}, {"reason", "emergency stop"}, {"source", "POST /api/estop"}}));
  EXPECT_TRUE(reg.to_json()["backends"].is_array());
}

// A reload: added, removed, changed and unchanged by name; an unchanged stage keeps its config
// (the same object) and state, a changed one its latch but not its link state; the configs a
// session may still hold stay valid after they were replaced or removed.
TEST(StageRegistry, ReplaceKeepsStateAndNeverFreesAConfig) {
  StageRegistry reg(parse_stages(kFile));
  const StageConfig* bench = reg.find("bench-1");
  const StageConfig* daq = reg.find("daq-1");
  reg.set_link("bench-1", "up", true);
  reg.set_link("daq-1", "up", true);
  reg.set_latch("daq-1", {true, "2026-01-01T00:00:00.000Z", "emergency stop", "POST /api/estop"});
  json next = kFile;
  next["stages"][1]["safety"]["x_max"] = 12.0;  // daq-1 changed
  next["stages"].push_back(kFile["stages"][0]);
  next["stages"][2]["name"] = "bench-2";        // added
  StageDiff d = reg.diff(parse_stages(next));
  EXPECT_EQ(d.added, std::vector<std::string>{"bench-2"});
  EXPECT_EQ(d.changed, std::vector<std::string>{"daq-1"});
  EXPECT_EQ(d.unchanged, std::vector<std::string>{"bench-1"});
  EXPECT_TRUE(d.removed.empty());
  EXPECT_EQ(reg.find("daq-1")->safety.x_max, 15.0);  // diff() changes nothing
  d = reg.replace(parse_stages(next));
  EXPECT_EQ(d.changed, std::vector<std::string>{"daq-1"});
  EXPECT_EQ(reg.names(), (std::vector<std::string>{"bench-1", "daq-1", "bench-2"}));
  EXPECT_EQ(reg.find("bench-1"), bench);  // the same object
  EXPECT_NE(reg.find("daq-1"), daq);
  EXPECT_EQ(reg.find("daq-1")->safety.x_max, 12.0);
  EXPECT_EQ(daq->safety.x_max, 15.0);  // the old one still readable (a session may hold it)
  const json j = reg.to_json();
  EXPECT_EQ(j["stages"][0]["link"], "up");
  EXPECT_EQ(j["stages"][1]["link"], "idle");
  EXPECT_TRUE(j["stages"][1]["estop"]["latched"]);
  EXPECT_FALSE(j["stages"][1]["last_contact"].is_null());
  EXPECT_EQ(j["stages"][2]["link"], "idle");

  // bench-1 removed: unknown from then on; its config object stays valid.
  json only = json::object();
  only["stages"] = json::array({next["stages"][1]});
  d = reg.replace(parse_stages(only));
  EXPECT_EQ(d.removed, (std::vector<std::string>{"bench-1", "bench-2"}));
  EXPECT_EQ(d.unchanged, std::vector<std::string>{"daq-1"});
  EXPECT_EQ(reg.find("bench-1"), nullptr);
  EXPECT_TRUE(reg.claim("bench-1", 0));  // refused: unknown
  EXPECT_EQ(bench->name, "bench-1");
}

}  // namespace
}  // namespace pealab::stages

// A body that is not JSON names the field where it broke (NaN, Infinity, a truncated array).
#include "json/json_body.hpp"

#include <gtest/gtest.h>

using pealab::json::ConfigError;
using pealab::json::parse_body;

namespace {
std::string field_of(const std::string& text) {
  try {
    parse_body(text);
  } catch (const ConfigError& e) {
    return e.field();
  }
  return "<parsed>";
}
}  // namespace

TEST(JsonBody, ParsesValidJson) {
  const auto j = parse_body(R"({"a": [1, 2.5, {"b": null}], "c": "x"})");
  EXPECT_EQ(j["a"][1], 2.5);
  EXPECT_TRUE(j["a"][2]["b"].is_null());
}

TEST(JsonBody, NamesTheFieldOfASyntaxError) {
  EXPECT_EQ(field_of(R"({"duration": NaN})"), "duration");
  EXPECT_EQ(field_of(R"({"reference": {"type": "sine", "frequency": Infinity}})"), "reference.frequency");
  EXPECT_EQ(field_of(R"({"reference": {"values": [1, 2, -Infinity]}})"), "reference.values[2]");
  EXPECT_EQ(field_of(R"({"disturbances": [{"time": 1}, {"time": nan}]})"), "disturbances[1].time");
  EXPECT_EQ(field_of(""), "");
  EXPECT_EQ(field_of("{"), "");
}

TEST(JsonBody, SaysWhyForNaN) {
  try {
    parse_body(R"({"dt": NaN})");
    FAIL();
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("NaN and Infinity are not JSON numbers"), std::string::npos) << e.what();
  }
}

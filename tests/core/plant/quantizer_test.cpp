#include "plant/quantizer.hpp"

#include <gtest/gtest.h>

#include <cmath>

namespace pealab {
namespace {

TEST(Quantizer, SixteenBitDacStepIsTenOver65535) {
  Quantizer dac(0.0, 10.0, 16);
  EXPECT_DOUBLE_EQ(dac.step(), 10.0 / 65535.0);
  const double q = dac.step();
  EXPECT_DOUBLE_EQ(dac(3.0 * q), 3.0 * q);
  EXPECT_DOUBLE_EQ(dac(3.49 * q), 3.0 * q);
  EXPECT_DOUBLE_EQ(dac(3.5 * q), 4.0 * q);  // round half up
  EXPECT_DOUBLE_EQ(dac(2.5001 * q), 3.0 * q);
}

TEST(Quantizer, ClampsToRange) {
  Quantizer dac(0.0, 10.0, 16);
  EXPECT_DOUBLE_EQ(dac(-1.0), 0.0);
  EXPECT_DOUBLE_EQ(dac(12.0), 65535.0 * dac.step());
  EXPECT_NEAR(dac(12.0), 10.0, 1e-12);
  EXPECT_DOUBLE_EQ(dac(std::nan("")), 0.0);  // never passes NaN to the stage
}

TEST(Quantizer, AdcRangeAndOffset) {
  Quantizer adc(0.0, 20.0, 16);
  EXPECT_NEAR(adc.step(), 20.0 / 65535.0, 1e-15);
  Quantizer offset(-5.0, 5.0, 8);
  EXPECT_DOUBLE_EQ(offset(-5.0), -5.0);
  EXPECT_NEAR(offset(0.0), -5.0 + std::floor(5.0 / (10.0 / 255.0) + 0.5) * (10.0 / 255.0), 1e-12);
}

TEST(Quantizer, DisabledOnlyClamps) {
  Quantizer q(0.0, 10.0, 16, false);
  EXPECT_DOUBLE_EQ(q(1.23456789), 1.23456789);
  EXPECT_DOUBLE_EQ(q(11.0), 10.0);
  EXPECT_DOUBLE_EQ(q(-0.1), 0.0);
}

// A link sends code(v); value(code(v)) must be operator()(v) bit for bit (server/hil relies on it).
TEST(Quantizer, CodeAndValueAreTheQuantisationSplitInTwo) {
  const Quantizer adc(0.0, 20.0, 16);
  EXPECT_EQ(adc.max_code(), 65535.0);
  for (double v = -1.0; v < 21.0; v += 0.0137) EXPECT_EQ(adc.value(adc.code(v)), adc(v)) << v;
  EXPECT_EQ(adc.code(-5.0), 0.0);
  EXPECT_EQ(adc.code(25.0), 65535.0);
  EXPECT_EQ(adc.code(std::nan("")), 0.0);
  EXPECT_EQ(adc.code(adc(7.3)), adc.code(7.3));  // a quantised value maps back to its own code
}

}  // namespace
}  // namespace pealab

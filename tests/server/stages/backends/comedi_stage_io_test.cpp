// ComediStageIo: what can be checked without a board (clear errors), and `comedi_board_test`,
// which needs a board at /dev/comedi0 and says so when there is none.
#include "stages/backends/comedi/comedi_stage_io.hpp"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <string>

namespace {

using pealab::stages::comedi::ComediStageIo;
using pealab::stages::Calibration;
using pealab::stages::comedi::ComediSettings;

TEST(ComediStageIo, AMissingDeviceIsAClearErrorNamingItAndTheCause) {
  ComediSettings s;
  s.device = "/dev/comedi_pealab_missing7";
  ComediStageIo io(s, Calibration{});
  try {
    io.open();
    FAIL() << "open() of a missing device returned";
  } catch (const std::runtime_error& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("comedi: cannot open /dev/comedi_pealab_missing7"), std::string::npos) << what;
    EXPECT_NE(what.find("No such file or directory"), std::string::npos) << what;
  }
  EXPECT_EQ(io.describe(), "comedi /dev/comedi_pealab_missing7");
  EXPECT_EQ(io.conversion(), "closed");
  EXPECT_THROW(io.begin(1, 0.0, 2e-4), std::runtime_error);  // not open: an error, not a crash
  EXPECT_FALSE(io.read(0, 0).ok);
  EXPECT_EQ(io.counters().lost, 1);
  io.close();  // harmless
}

TEST(ComediStageIo, ANonDeviceFileIsAnError) {
  ComediSettings s;
  s.device = "/dev/null";  // exists, but is no comedi device
  ComediStageIo io(s, Calibration{});
  EXPECT_THROW(io.open(), std::runtime_error);
}

TEST(ComediStageIo, BadSettingsNameTheField) {
  ComediSettings s;
  s.ai_aref = "floating";
  try {
    ComediStageIo io(s, Calibration{});
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("comedi.ai_aref"), std::string::npos) << e.what();
  }
  s = ComediSettings{};
  Calibration c;
  c.um_per_v = NAN;
  EXPECT_THROW(ComediStageIo(s, c), std::invalid_argument);
}

// Needs a DAQ board with an analog output wired to an analog input (or to the amplifier and
// sensor of a stage at rest): writes two voltages and reads them back through the board.
TEST(ComediStageIo, comedi_board_test) {
  if (access("/dev/comedi0", F_OK) != 0) GTEST_SKIP() << "needs a Comedi DAQ board: /dev/comedi0 is absent";
  ComediSettings s;  // the first AO and AI subdevices, channel 0, range 0, ground
  Calibration c;
  ComediStageIo io(s, c);
  io.open();
  std::printf("conversion: %s\n", io.conversion().c_str());
  io.begin(1, 0.0, 2e-4);
  for (double u : {1.0, 2.0}) {
    const double applied = io.write(0, u);
    EXPECT_NEAR(applied, u, 0.01);
    const auto m = io.read(1, 0);
    ASSERT_TRUE(m.ok);
    EXPECT_TRUE(std::isfinite(m.x_um));
  }
  io.write(0, 0.0);
  io.close();
}

}  // namespace

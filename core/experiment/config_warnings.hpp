#pragma once
// Warnings about a valid experiment that will probably not do what its author meant: a
// reference the sample rate cannot represent (above Nyquist), a metrics window shorter than one
// period of the reference, or one the stage cannot follow (outside its static stroke or its
// sensor's range). The run is still accepted; the warnings go
// back with the submission (POST /api/runs `warnings`) and are stored with the run.
#include <array>
#include <string>
#include <string_view>
#include <vector>

#include "experiment/experiment_config.hpp"

namespace pealab {

/// Every code config_warnings() gives, in the order of its checks: the one list the API document
/// and the dashboard read.
inline constexpr std::array<std::string_view, 4> kConfigWarningCodes{"nyquist", "short_window", "stroke",
                                                                     "sensor_range"};

struct ConfigWarning {
  std::string code;     ///< one of kConfigWarningCodes
  std::string field;    ///< the experiment JSON path at fault, e.g. "reference.frequency"
  std::string message;  ///< one sentence with the numbers
};

/// Every warning of `cfg`, in field order.
std::vector<ConfigWarning> config_warnings(const ExperimentConfig& cfg);

}  // namespace pealab

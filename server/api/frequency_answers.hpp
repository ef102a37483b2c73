#pragma once
// The answers of GET /api/runs/{id}/frf and GET /api/runs/{id}/loop from a stored run's config
// and trace columns (the routes fetch them; nothing here knows HTTP or the database).
//
// frf: H = output/input with what each bin knows (signal/frf: `valid`, `averages`, `input_psd`);
// a multisine that declares its period is analysed over whole periods without a window (the
// reference's period for any pair, the probe's for input `exc`), anything else with Welch.
// loop: the run's probe (experiment/probe) as S, T, PS/KS and margins.
// Both warn when more than 1 % of the analysed samples sit at a DAC rail.
#include <limits>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>

#include "experiment/experiment_config.hpp"

namespace pealab::api {

/// A query that cannot be answered: 400 naming `field` ("" for the run itself: 409).
struct BadQuery : std::invalid_argument {
  BadQuery(std::string f, const std::string& msg) : std::invalid_argument(msg), field(std::move(f)) {}
  std::string field;
};

/// The analysis window and estimator choices of both answers.
struct ResponseQuery {
  double from = 0.0;  ///< s
  double to = std::numeric_limits<double>::infinity();
  std::size_t segment = 0;  ///< Welch segment (0: automatic)
  double f_max = std::numeric_limits<double>::infinity();
  std::string method = "auto";  ///< auto (periodic when declared) | welch | periodic
};

/// Columns of one run over its whole record (t first); `u` may be empty (no rail check).
struct ResponseColumns {
  std::span<const double> t, input, output, u;
};

/// GET /api/runs/{id}/frf's body (beside id, input, output, which the route adds): fs, method,
/// segment, window, f, mag_db, phase_deg, coherence, valid, averages, input_psd, warnings,
/// dac_rail_fraction. `cfg` nullopt: a run whose config no longer parses (Welch, no rail check).
nlohmann::json frf_answer(const std::optional<ExperimentConfig>& cfg, const std::string& input, double fs,
                          const ResponseColumns& c, const ResponseQuery& q);

/// GET /api/runs/{id}/loop's body: at, S, T, PS | KS, margins, window, warnings,
/// dac_rail_fraction. `input` holds the probe (channel exc), `output` the measured x.
nlohmann::json loop_answer(const ExperimentConfig& cfg, const ResponseColumns& c, const ResponseQuery& q);

}  // namespace pealab::api

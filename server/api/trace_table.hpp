#pragma once
// A window of a run's trace as columns (t first), and what the API does with one: min/max
// decimation, and the JSON, CSV and MATLAB encodings.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace pealab::api {

struct TraceTable {
  std::vector<std::string> names;            ///< "t" first
  std::vector<std::vector<double>> columns;  ///< same length each
  bool decimated = false;
  std::size_t rows() const noexcept { return columns.empty() ? 0 : columns[0].size(); }
};

/// Indices [begin, end) of the samples of a sorted time column with from <= t <= to.
std::pair<std::size_t, std::size_t> time_window(std::span<const double> t, std::optional<double> from,
                                                std::optional<double> to);

/// Min/max decimation. The rows are cut into B equal buckets, B = max(1, (max_points - 2) / (2 C))
/// with C the number of channels other than t; each bucket keeps, for every one of those
/// channels, the row of its minimum and the row of its maximum; the first and last rows are
/// always kept. The kept rows (sorted, each once) number at most max(max_points, 2 + 2 C), and
/// every extreme of every channel stays visible at its true time. Returns all rows (and
/// decimated = false) when there are no more than max_points.
std::vector<std::size_t> minmax_rows(const std::vector<std::span<const double>>& channels, std::size_t rows,
                                     std::size_t max_points);

/// Keeps only `rows` of every column; marks the table decimated.
void keep_rows(TraceTable& table, const std::vector<std::size_t>& rows);
/// Decimates in place when the table has more than max_points rows (max_points 0: never).
void decimate(TraceTable& table, std::size_t max_points);

/// Appends {"t":[...],"x":[...]} (shortest round-trip numbers; non-finite as null).
void append_columns_json(std::string& out, const TraceTable& table);
/// Appends one number as JSON (null when not finite).
void append_json_number(std::string& out, double v);
/// Appends a JSON string literal.
void append_json_string(std::string& out, std::string_view s);

/// What an exported trace says about itself: the run, its config and metrics, the channels' units.
struct TraceMeta {
  std::int64_t id = 0;
  std::string name;
  std::string config_json = "{}", metrics_json = "null";
  std::vector<std::string> units;  ///< one per table column ("" when unknown)
};

/// Unit of a recorded channel: s, um or V for the fixed channels, "" for a controller internal.
std::string channel_unit(const std::string& name);

/// With `meta`: "# key: value" comment lines (run id, name, units per channel, config JSON,
/// metrics JSON) first; then a header row of names and one row per sample.
std::string to_csv(const TraceTable& table, const TraceMeta* meta = nullptr);
/// A MATLAB v5 (or v7.3 when `v73`) .mat file with one double column vector per channel, and
/// with `meta` a struct `pealab` (run_id, name, channels, units.<channel>, config and metrics as
/// JSON text, and metrics.<name> numbers). Returns nullopt and sets `error` when matio fails.
std::optional<std::string> to_mat(const TraceTable& table, bool v73, std::string& error,
                                  const TraceMeta* meta = nullptr);

}  // namespace pealab::api

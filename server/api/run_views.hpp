#pragma once
// The JSON views of a run shared by the routes and the WebSocket stream: its summary and detail
// (with live progress while it runs), its channels, and windows of its trace (stored, or what
// a running run has published), with the large-answer rules every trace answer follows.
#include <atomic>
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "api/options.hpp"
#include "api/trace_table.hpp"
#include "db/run_store.hpp"
#include "runs/run_manager.hpp"

namespace pealab::api {

class RunViews {
 public:
  RunViews(db::RunStore& store, runs::RunManager& runs, const ApiOptions& options)
      : store_(store), runs_(runs), options_(options) {}
  RunViews(const RunViews&) = delete;
  RunViews& operator=(const RunViews&) = delete;

  db::RunStore& store() const noexcept { return store_; }
  runs::RunManager& runs() const noexcept { return runs_; }
  const ApiOptions& options() const noexcept { return options_; }

  /// A run summary (API "Run summary"), with live progress while it runs.
  nlohmann::json summary(const db::RunRow& row) const;
  /// The summary plus config, channels, samples, finals, timing, plugin (and the latest events).
  nlohmann::json detail(const db::RunRow& row, bool with_events) const;
  /// Channel names a run records (stored, live, or from its controller's registry entry).
  std::vector<std::string> channel_names(const db::RunRow& row) const;

  /// Called with the rows and channels of a window once its time column is known, before the
  /// other channels are read; throws (ApiError) to refuse it.
  using Admit = std::function<void(std::size_t rows, std::size_t channels)>;
  /// Stored samples [from, to] (run time) of a finished run, `names` validated ("t" first).
  TraceTable stored_trace(std::int64_t id, const std::vector<std::string>& names, std::optional<double> from,
                          std::optional<double> to, const Admit& admit = {}) const;
  /// Samples [begin, end) of a live run's published rows.
  static TraceTable live_rows(const runs::LiveRun& run, const std::vector<std::string>& names, std::size_t begin,
                              std::size_t end);
  /// A finished run's trace or a running run's published samples, windowed (409 when it has none).
  TraceTable window(const db::RunRow& row, const std::vector<std::string>& names, std::optional<double> from,
                    std::optional<double> to, const Admit& admit = {}) const;

  /// One of the `max_large_responses` slots for building a large answer (released on destruction).
  class LargeSlot {
   public:
    LargeSlot() = default;
    LargeSlot(const LargeSlot&) = delete;
    LargeSlot& operator=(const LargeSlot&) = delete;
    ~LargeSlot() {
      if (count_) count_->fetch_sub(1);
    }
    bool held() const noexcept { return count_ != nullptr; }

   private:
    friend class RunViews;
    std::atomic<int>* count_ = nullptr;
  };

  /// The large-answer rules for an answer that reads `read_values` and returns `out_values`
  /// (samples x channels): 413 (ApiError) beyond max_response_values out; beyond
  /// large_response_values read, takes `slot` (503 when all are taken).
  void admit_answer(double read_values, double out_values, LargeSlot& slot) const;
  /// Takes `slot` (no-op when held); throws ApiError 503 when all are taken.
  void take_large(LargeSlot& slot) const;

 private:
  db::RunStore& store_;
  runs::RunManager& runs_;
  const ApiOptions& options_;
  mutable std::atomic<int> large_responses_{0};  ///< large trace/compare answers being built
};

/// The 413 message of an answer of `values` samples x channels over `cap` (with what to do instead).
std::string too_large(double values, double cap);
/// A stored JSON text as JSON (null when absent or unreadable).
nlohmann::json parse_stored(const std::optional<std::string>& s);
/// The events of a page as the API shows them: [{id, t, kind, payload, created_at}].
nlohmann::json events_json(const db::EventPage& page);

}  // namespace pealab::api

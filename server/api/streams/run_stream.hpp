#pragma once
// The application side of GET /api/runs/{id}/stream (a WebSocket): the first lookup and the
// hello, then for a running run a frame with the samples published since the last one at each
// tick (built on the frame pool when its turn to be written comes), its events, its status and
// a stage run's timing; for a stored run the replay, window by window (read and serialised on
// the database pool) or decimated whole (a large answer, on the large-answer pool); and the
// final message. The viewer may send {"set": {"name": value}} to tune a running run. The
// session (server/http/websocket_session) owns the socket, the queue and every bound.
#include <cstdint>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "api/run_views.hpp"
#include "api/trace_table.hpp"
#include "http/stream.hpp"
#include "runs/live_run.hpp"

namespace pealab::api::streams {

class RunStream final : public http::Stream {
 public:
  /// `query`: max_points (decimate each frame, or the whole replay), channels (a,b,c).
  RunStream(const RunViews& views, std::int64_t run_id, std::map<std::string, std::string> query);

  void start(http::StreamSink& sink) override;
  void on_tick() override;
  void on_drained() override;
  void on_message(const std::string& text) override;
  std::string describe() const override { return "run=" + std::to_string(run_id_); }

 private:
  /// What the first lookup (on the pool) found.
  struct Start {
    std::shared_ptr<runs::LiveRun> live;
    std::vector<std::string> names;
    std::string hello;
    std::int64_t stored_rows = 0;
    std::string last_status;
  };
  Start lookup() const;
  void started(Start s);
  void pump(bool tick);
  void pump_stored();
  void replay_slice();
  void fail(unsigned status, const std::string& message);
  void send_final(const std::string& status, nlohmann::json metrics, nlohmann::json error, nlohmann::json timing);
  std::size_t estimate_bytes(std::int64_t rows) const;

  const RunViews& views_;
  const std::int64_t run_id_;
  std::map<std::string, std::string> query_;
  http::StreamSink* sink_ = nullptr;
  std::size_t max_points_ = 0;
  std::shared_ptr<const std::vector<std::string>> names_;  // channels sent, "t" first
  std::int64_t rows_per_frame_ = 1;

  std::shared_ptr<runs::LiveRun> live_;  // null: replay of a stored run
  std::int64_t stored_rows_ = 0;
  std::int64_t cursor_ = 0;  // next sample to send
  std::size_t events_seen_ = 0;
  std::string last_status_;
  unsigned ticks_ = 0;
  bool started_ = false, building_ = false, done_ = false;
  // A decimated stored replay (max_points): the kept rows and their original indices.
  std::optional<TraceTable> replay_;
  std::vector<std::size_t> replay_rows_;
  std::size_t replay_pos_ = 0, replay_held_ = 0;
};

}  // namespace pealab::api::streams

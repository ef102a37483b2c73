#include "api/streams/run_stream.hpp"

#include <algorithm>
#include <charconv>

#include "api/errors.hpp"
#include "api/param_result.hpp"
#include "json/json_body.hpp"

namespace pealab::api::streams {

using Json = nlohmann::json;
using http::Lane;
using http::MessageKind;

namespace {

std::vector<std::string> split(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= s.size()) {
    const auto j = std::min(s.find(',', i), s.size());
    if (j > i) out.push_back(s.substr(i, j - i));
    i = j + 1;
  }
  return out;
}

std::string frame_text(std::int64_t seq, std::int64_t from, std::int64_t n, const TraceTable& t, std::int64_t dropped) {
  std::string out = "{\"type\":\"frame\",\"seq\":" + std::to_string(seq) + ",\"from_step\":" + std::to_string(from) +
                    ",\"n\":" + std::to_string(n) + ",\"decimated\":" + (t.decimated ? "true" : "false") +
                    ",\"columns\":";
  append_columns_json(out, t);
  out += ",\"dropped\":" + std::to_string(dropped) + "}";
  return out;
}

// A serialized number with its comma: ~20 bytes at most for a double (shortest round trip).
constexpr std::size_t kBytesPerValue = 20;

}  // namespace

RunStream::RunStream(const RunViews& views, std::int64_t run_id, std::map<std::string, std::string> query)
    : views_(views), run_id_(run_id), query_(std::move(query)) {}

void RunStream::start(http::StreamSink& sink) {
  sink_ = &sink;
  if (auto it = query_.find("max_points"); it != query_.end()) {
    std::size_t v = 0;
    const auto r = std::from_chars(it->second.data(), it->second.data() + it->second.size(), v);
    // A decimated frame is at most ws_max_frame_rows rows.
    if (r.ec == std::errc() && v >= 2) max_points_ = std::min(v, sink.limits().ws_max_frame_rows);
  }
  // The first lookup reads the database: on the pool, then back to the session's strand.
  auto found = std::make_shared<std::optional<Start>>();
  auto error = std::make_shared<std::string>();
  const bool posted = sink.offload(
      Lane::kLight,
      [this, found, error] {
        try {
          *found = lookup();
        } catch (const std::exception& e) {
          *error = std::string("cannot stream: ") + e.what();
        }
      },
      [this, found, error] {
        if (!*found) return fail(500, *error);
        started(std::move(**found));
      });
  if (!posted) fail(503, "the server is busy: retry shortly");
}

RunStream::Start RunStream::lookup() const {
  Start s;
  s.live = views_.runs().find(run_id_);
  auto row = views_.store().get_run(run_id_);
  if (!row) throw std::runtime_error("the run was deleted");
  if (!s.live && !db::is_terminal_status(row->status)) {
    // It ended between the lookups: read it again, now stored.
    row = views_.store().get_run(run_id_);
    if (!row || !db::is_terminal_status(row->status)) throw std::runtime_error("the run is in an unknown state");
  }
  const auto all = views_.channel_names(*row);
  s.names = {"t"};
  std::vector<std::string> asked = all;
  if (auto it = query_.find("channels"); it != query_.end() && !it->second.empty()) asked = split(it->second);
  for (const auto& c : asked)
    if (c != "t" && std::find(all.begin(), all.end(), c) != all.end() &&
        std::find(s.names.begin(), s.names.end(), c) == s.names.end())
      s.names.push_back(c);

  Json params = Json::object();
  if (s.live) {
    params = s.live->params();
    s.last_status = s.live->status();
  } else if (auto cfg = Json::parse(row->config_json, nullptr, false); cfg.is_object()) {
    params = cfg["controller"].value("params", Json::object());
  }
  Json hello = {{"type", "hello"}, {"run", views_.summary(*row)}, {"channels", s.names}, {"dt", row->dt},
                {"total_steps", row->total_steps}, {"params", params}};
  s.hello = hello.dump();
  if (!s.live) {
    const auto ch = views_.store().channels(run_id_);
    s.stored_rows = ch.empty() ? 0 : ch[0].samples;
  }
  return s;
}

void RunStream::started(Start s) {
  started_ = true;
  live_ = std::move(s.live);
  names_ = std::make_shared<const std::vector<std::string>>(std::move(s.names));
  stored_rows_ = s.stored_rows;
  last_status_ = std::move(s.last_status);
  const auto& limits = sink_->limits();
  rows_per_frame_ = static_cast<std::int64_t>(std::clamp<std::size_t>(
      limits.ws_frame_bytes / (names_->size() * kBytesPerValue), 64, limits.ws_max_frame_rows));
  sink_->send(std::move(s.hello));
  if (!live_) return pump_stored();
  sink_->start_ticks();
}

void RunStream::fail(unsigned status, const std::string& message) {
  done_ = true;
  sink_->fail(status, message);
}

void RunStream::on_message(const std::string& text) {
  Json msg;
  try {
    msg = json::parse_body(text);  // bounded nesting, like every REST body
  } catch (const std::exception&) {
    msg = Json();
  }
  if (!msg.is_object() || !msg.contains("set")) {
    sink_->send(Json{{"type", "error"}, {"error", "expected {\"set\": {\"name\": value}}"}}.dump());
    return;
  }
  // The worker answers from its thread: the answer comes back to the session's strand.
  views_.runs().set_params(run_id_, msg["set"], [post = sink_->poster(), this](runs::ParamResult r) {
    post([this, r = std::move(r)] {
      Json body = param_body(r);
      body["type"] = param_status(r) == 200 ? "ack" : "error";
      sink_->send(body.dump());
    });
  });
}

void RunStream::on_tick() { pump(true); }

void RunStream::on_drained() {
  if (done_) return;
  if (live_) return pump(false);
  try {
    pump_stored();
  } catch (const std::exception& e) {  // e.g. a corrupt stored trace: say so, never crash the I/O thread
    done_ = true;
    sink_->send(Json{{"type", "error"}, {"error", std::string("cannot stream: ") + e.what()}}.dump());
    sink_->finish();
  }
}

std::size_t RunStream::estimate_bytes(std::int64_t rows) const {
  std::size_t r = static_cast<std::size_t>(rows);
  if (max_points_) r = std::min(r, std::max(max_points_, 2 + 2 * (names_->size() - 1)));
  return 128 + r * names_->size() * kBytesPerValue;
}

void RunStream::pump(bool tick) {
  if (!live_ || done_) return;
  const runs::LiveState state = live_->state();
  if (state != runs::LiveState::kQueued) {
    const std::int64_t published = live_->published();
    const std::int64_t max_rows =
        max_points_ ? static_cast<std::int64_t>(sink_->limits().ws_max_frame_rows) : rows_per_frame_;
    // On a tick: what is new (a slow viewer then drops old frames). After a write: only when
    // nothing is waiting, so a late viewer catches up, frame by small frame, as fast as it reads.
    if (published > cursor_ && (tick || sink_->frames_queued() == 0)) {
      const std::int64_t from = cursor_, n = std::min(published - cursor_, max_rows);
      // Serialised on the frame pool from the published rows (never rewritten once published).
      auto build = [live = live_, names = names_, from, n, max_points = max_points_](std::int64_t seq,
                                                                                     std::int64_t dropped) {
        TraceTable t = RunViews::live_rows(*live, *names, static_cast<std::size_t>(from),
                                           static_cast<std::size_t>(from + n));
        if (max_points) decimate(t, max_points);
        return frame_text(seq, from, n, t, dropped);
      };
      sink_->send_frame(std::move(build), estimate_bytes(n));
      cursor_ += n;
    }
  }
  if (!tick) return;
  std::vector<runs::LiveEvent> events;
  events_seen_ = live_->events_since(events_seen_, events);
  for (const auto& e : events)
    sink_->send(Json{{"type", "event"},
                     {"event", {{"t", e.t ? Json(*e.t) : Json(nullptr)}, {"kind", e.kind}, {"payload", e.payload}}}}
                    .dump(),
                MessageKind::kEvent);
  const std::string status = live_->status();
  if (status != last_status_ || ++ticks_ % 8 == 0) {
    last_status_ = status;
    const std::int64_t steps = live_->published(), total = live_->total_steps();
    sink_->send(Json{{"type", "status"},
                     {"status", status},
                     {"progress", total > 0 ? static_cast<double>(steps) / static_cast<double>(total) : 0.0},
                     {"t", steps > 0 ? live_->time_of(steps - 1) : live_->time_of(0)},
                     {"steps", steps},
                     {"dropped", sink_->dropped()},
                     {"events_dropped", sink_->events_dropped()}}
                    .dump(),
                MessageKind::kStatus);
  }
  if (live_->on_stage() && ticks_ % 8 == 0) {  // a stage run's live Timing panel, ~4 times a second
    Json timing = live_->live_timing();
    if (!timing.is_null()) sink_->send(Json{{"type", "timing"}, {"timing", std::move(timing)}}.dump());
  }
  if (state == runs::LiveState::kDone && cursor_ >= live_->published()) {
    if (auto f = live_->final_result())
      send_final(f->status, f->metrics, f->error ? Json(*f->error) : Json(nullptr), f->timing);
  }
}

void RunStream::pump_stored() {
  if (!started_ || done_ || building_ || !sink_->idle()) return;
  if (cursor_ < stored_rows_ && max_points_) {
    if (replay_) return replay_slice();
    // The whole stored run, decimated: it reads every sample of the channels asked, so it is a
    // large answer (at most max_large_responses at once; 413 beyond max_response_values out).
    building_ = true;
    struct Result {
      std::optional<TraceTable> table;
      std::vector<std::size_t> rows;
      unsigned status = 0;
      std::string error;
    };
    auto res = std::make_shared<Result>();
    const bool posted = sink_->offload(
        Lane::kHeavy,
        [this, res] {
          try {
            RunViews::LargeSlot slot;
            const double c = static_cast<double>(names_->size());
            const double n = static_cast<double>(stored_rows_);
            const double kept =
                std::min(n, static_cast<double>(std::max<std::size_t>(max_points_, 2 + 2 * (names_->size() - 1))));
            views_.admit_answer(n * c, kept * c, slot);
            res->table = views_.stored_trace(run_id_, *names_, std::nullopt, std::nullopt);
            std::vector<std::span<const double>> channels;
            for (std::size_t i = 1; i < res->table->columns.size(); ++i) channels.emplace_back(res->table->columns[i]);
            res->rows = minmax_rows(channels, res->table->rows(), max_points_);
            if (res->rows.size() < res->table->rows()) keep_rows(*res->table, res->rows);
          } catch (const ApiError& e) {
            res->status = e.status();
            res->error = e.what();
            res->table.reset();
          } catch (const std::exception& e) {
            res->status = 500;
            res->error = e.what();
            res->table.reset();
          }
        },
        [this, res] {
          building_ = false;
          if (!res->table) return fail(res->status, res->error);
          std::size_t bytes = 0;
          for (const auto& col : res->table->columns) bytes += col.size() * sizeof(double);
          // The kept rows stay in memory until sent: they count against the budget too.
          if (!sink_->hold(bytes))
            return fail(503, "the server holds too much WebSocket data for viewers: retry shortly");
          replay_held_ = bytes;
          replay_ = std::move(*res->table);
          replay_rows_ = std::move(res->rows);
          pump_stored();
        });
    if (!posted) {
      building_ = false;
      fail(503, "the server is busy building large answers: retry shortly");
    }
    return;
  }
  if (cursor_ < stored_rows_) {
    // The next window, read and serialized on the pool; one frame in flight per viewer.
    const std::int64_t from = cursor_, n = std::min(stored_rows_ - cursor_, rows_per_frame_);
    const std::int64_t seq = sink_->next_seq(), dropped = sink_->dropped();
    cursor_ += n;
    building_ = true;
    auto text = std::make_shared<std::string>();
    auto error = std::make_shared<std::string>();
    const bool posted = sink_->offload(
        Lane::kLight,
        [this, from, n, seq, dropped, text, error] {
          try {
            TraceTable t;
            for (auto& c : views_.store().load_channels(run_id_, *names_, from, from + n)) {
              t.names.push_back(c.name);
              t.columns.push_back(std::move(c.samples));
            }
            *text = frame_text(seq, from, n, t, dropped);
          } catch (const std::exception& e) {
            *error = e.what();
          }
        },
        [this, text, error] {
          building_ = false;
          if (!error->empty()) return fail(500, "cannot read the trace: " + *error);
          sink_->send_frame_text(std::move(*text));
        });
    if (!posted) {
      building_ = false;
      fail(503, "the server is busy: retry shortly");
    }
    return;
  }
  // Everything sent: the final message, read on the pool.
  building_ = true;
  auto row = std::make_shared<std::optional<db::RunRow>>();
  const bool posted = sink_->offload(
      Lane::kLight,
      [this, row] {
        try {
          *row = views_.store().get_run(run_id_);
        } catch (const std::exception&) {
        }
      },
      [this, row] {
        building_ = false;
        if (!*row) {
          done_ = true;
          return sink_->finish();
        }
        const db::RunRow& r = **row;
        Json metrics = nullptr;
        if (r.metrics_json) metrics = Json::parse(*r.metrics_json, nullptr, false);
        Json timing = nullptr;  // a stage run's real-time figures
        if (r.timing_json) timing = Json::parse(*r.timing_json, nullptr, false);
        if (timing.is_discarded()) timing = nullptr;
        send_final(r.status, metrics, r.error ? Json(*r.error) : Json(nullptr), std::move(timing));
      });
  if (!posted) {
    building_ = false;
    fail(503, "the server is busy: retry shortly");
  }
}

void RunStream::replay_slice() {
  const std::size_t rows = replay_->rows();
  if (replay_pos_ >= rows) {
    cursor_ = stored_rows_;
    sink_->release(replay_held_);
    replay_held_ = 0;
    replay_.reset();
    std::vector<std::size_t>().swap(replay_rows_);
    return pump_stored();
  }
  const std::size_t b = replay_pos_, e = std::min(rows, b + static_cast<std::size_t>(rows_per_frame_));
  TraceTable t;
  t.names = replay_->names;
  t.decimated = replay_->decimated;
  for (const auto& col : replay_->columns)
    t.columns.emplace_back(col.begin() + static_cast<std::ptrdiff_t>(b), col.begin() + static_cast<std::ptrdiff_t>(e));
  // Each slice covers the original steps from its first kept row to the next slice's first,
  // so consecutive slices leave no step gap (a viewer marks gaps by from_step).
  const auto from = static_cast<std::int64_t>(replay_rows_.empty() ? b : replay_rows_[b]);
  const auto to = e < rows ? static_cast<std::int64_t>(replay_rows_.empty() ? e : replay_rows_[e]) : stored_rows_;
  replay_pos_ = e;
  sink_->send_frame_text(frame_text(sink_->next_seq(), from, to - from, t, sink_->dropped()));
}

void RunStream::send_final(const std::string& status, Json metrics, Json error, Json timing) {
  Json f = {{"type", "final"}, {"status", status}, {"metrics", std::move(metrics)}, {"error", std::move(error)}};
  if (!timing.is_null()) f["timing"] = std::move(timing);
  f["dropped"] = sink_->dropped();
  f["events_dropped"] = sink_->events_dropped();
  done_ = true;
  sink_->send(f.dump());
  sink_->finish();
}

}  // namespace pealab::api::streams

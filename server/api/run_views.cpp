#include "api/run_views.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <tuple>

#include "api/errors.hpp"
#include "control/controller.hpp"
#include "experiment/experiment.hpp"

namespace pealab::api {

using Json = nlohmann::json;

namespace {

Json opt(const std::optional<std::string>& s) { return s ? Json(*s) : Json(nullptr); }

}  // namespace

std::string too_large(double values, double cap) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "the answer would hold %.0f values (samples x channels), more than the %.0f allowed",
                values, cap);
  return std::string(buf) +
         ": narrow the window (from/to), select fewer channels (channels=x,u), or decimate (max_points=N)";
}

Json parse_stored(const std::optional<std::string>& s) {
  if (!s) return nullptr;
  try {
    return Json::parse(*s);
  } catch (const Json::exception&) {
    return nullptr;
  }
}

Json events_json(const db::EventPage& page) {
  Json ev = Json::array();
  for (const auto& e : page.events)
    ev.push_back({{"id", e.id}, {"t", e.t ? Json(*e.t) : Json(nullptr)}, {"kind", e.kind},
                  {"payload", parse_stored(e.payload_json)}, {"created_at", e.created_at}});
  return ev;
}

std::vector<std::string> RunViews::channel_names(const db::RunRow& row) const {
  if (auto stored = store_.channels(row.id); !stored.empty()) {
    std::vector<std::string> names;
    for (auto& c : stored) names.push_back(c.name);
    return names;
  }
  if (auto live = runs_.find(row.id); live && live->state() != runs::LiveState::kQueued && !live->channel_names().empty())
    return live->channel_names();
  // Not run yet: what Experiment records for this controller (fixed channels, then internals).
  std::vector<std::string> names;
  for (const auto& c : fixed_channels()) names.emplace_back(c.name);
  if (const ControllerDescriptor* info = find_controller(row.controller))
    for (const auto& sig : info->signals) names.emplace_back(sig.name);
  return names;
}

Json RunViews::summary(const db::RunRow& r) const {
  double progress = 0.0;
  std::int64_t steps = r.steps_done;
  if (r.status == "completed") {
    progress = 1.0;
  } else if (r.status == "running") {
    if (auto live = runs_.find(r.id)) steps = live->published();
    progress = r.total_steps > 0 ? static_cast<double>(steps) / static_cast<double>(r.total_steps) : 0.0;
  } else if (r.status != "queued" && r.total_steps > 0) {
    progress = static_cast<double>(steps) / static_cast<double>(r.total_steps);
  }
  return {{"id", r.id},
          {"name", r.name},
          {"scenario", r.scenario},
          {"status", r.status},
          {"controller", r.controller},
          {"backend", r.backend},
          {"pace", r.pace},
          {"created_at", r.created_at},
          {"started_at", opt(r.started_at)},
          {"finished_at", opt(r.finished_at)},
          {"progress", std::clamp(progress, 0.0, 1.0)},
          {"metrics", parse_stored(r.metrics_json)},
          {"error", opt(r.error)},
          {"reason", opt(r.error)},
          {"stage", opt(r.stage)},
          {"version", r.version},
          {"suite_id", r.suite_id ? Json(*r.suite_id) : Json(nullptr)},
          // Where the gains came from (controller.preset, and the tuning job that wrote it) and
          // what the user keeps on the run (PATCH /api/runs/{id}).
          {"preset", opt(r.preset)},
          {"tune_job", r.tune_job ? Json(*r.tune_job) : Json(nullptr)},
          {"tags", r.tags},
          {"note", r.note}};
}

Json RunViews::detail(const db::RunRow& row, bool with_events) const {
  Json j = summary(row);
  j["config"] = parse_stored(row.config_json);
  j["channels"] = channel_names(row);
  j["dt"] = row.dt;
  j["total_steps"] = row.total_steps;
  std::int64_t samples = row.steps_done;
  if (row.status == "running")
    if (auto live = runs_.find(row.id)) samples = live->published();
  j["samples"] = samples;
  j["finals"] = parse_stored(row.finals_json);
  j["timing"] = parse_stored(row.timing_json);
  if (j["timing"].is_null() && row.stage && row.status == "running")
    if (auto live = runs_.find(row.id)) j["timing"] = live->live_timing();
  j["plugin_file"] = opt(row.plugin_file);
  j["plugin_sha256"] = opt(row.plugin_sha256);
  if (with_events) {
    // The latest events only (a run may have a thousand): older ones via /api/runs/{id}/events.
    const auto page = store_.latest_events(row.id, options_.detail_events);
    j["events"] = events_json(page);
    j["events_total"] = page.total;
    j["events_dropped"] = page.dropped;
  }
  return j;
}

TraceTable RunViews::stored_trace(std::int64_t id, const std::vector<std::string>& names, std::optional<double> from,
                             std::optional<double> to, const Admit& admit) const {
  TraceTable table;
  const auto info = store_.channels(id);
  const auto ti = std::find_if(info.begin(), info.end(), [](const db::ChannelInfo& c) { return c.name == "t"; });
  if (ti == info.end() || ti->samples <= 0) return table;
  const std::int64_t n = ti->samples;
  const std::size_t channels = names.size() + (names.empty() || names[0] != "t" ? 1 : 0);
  // The size check comes before any column is read: the stored sample count and dt bound the
  // rows of [from, to] (t_k = t_0 + k dt, t_0 read alone), so a refused answer reads nothing big.
  std::int64_t lo = 0, hi = n;
  if ((from || to) && ti->dt > 0) {
    const auto first = store_.load_channels(id, {"t"}, 0, 1);
    if (!first.empty() && !first[0].samples.empty() && std::isfinite(first[0].samples[0])) {
      const double t0 = first[0].samples[0];
      const auto clamp_row = [n](double k) {
        return static_cast<std::int64_t>(std::clamp(k, 0.0, static_cast<double>(n)));
      };
      if (from) lo = clamp_row(std::floor((*from - t0) / ti->dt) - 1);
      if (to) hi = clamp_row(std::ceil((*to - t0) / ti->dt) + 2);
      if (hi < lo) hi = lo;
    }
  }
  if (admit) admit(static_cast<std::size_t>(hi - lo), channels);
  auto t = store_.load_channels(id, {"t"}, lo, hi);
  if (t.empty()) return table;
  const auto& tv = t[0].samples;
  // Sample times that are not on the k dt grid (a recorded clock): the estimate may have cut
  // the window short; then read the whole time column (already admitted: same upper bound).
  const bool cut_short = (lo > 0 && from && !tv.empty() && tv.front() >= *from) ||
                         (hi < n && to && !tv.empty() && tv.back() <= *to);
  std::size_t b = 0, e = 0;
  std::int64_t base = lo;
  if (cut_short) {
    t = store_.load_channels(id, {"t"});
    base = 0;
    std::tie(b, e) = time_window(t[0].samples, from, to);
    if (admit) admit(e - b, channels);
  } else {
    std::tie(b, e) = time_window(tv, from, to);
  }
  auto& tt = t[0].samples;
  table.names.push_back("t");
  if (b == 0 && e == tt.size())
    table.columns.push_back(std::move(tt));  // the whole column read: no copy
  else
    table.columns.emplace_back(tt.begin() + static_cast<std::ptrdiff_t>(b), tt.begin() + static_cast<std::ptrdiff_t>(e));
  std::vector<std::string> rest(names.begin() + (names.empty() || names[0] != "t" ? 0 : 1), names.end());
  const std::int64_t rb = base + static_cast<std::int64_t>(b), re = base + static_cast<std::int64_t>(e);
  for (auto& c : store_.load_channels(id, rest, rb, re)) {
    table.names.push_back(c.name);
    table.columns.push_back(std::move(c.samples));
  }
  return table;
}

TraceTable RunViews::live_rows(const runs::LiveRun& run, const std::vector<std::string>& names, std::size_t begin,
                          std::size_t end) {
  TraceTable table;
  const auto& all = run.channel_names();
  const auto& cols = run.columns();
  end = std::min<std::size_t>(end, static_cast<std::size_t>(run.published()));
  begin = std::min(begin, end);
  for (const auto& n : names) {
    const auto it = std::find(all.begin(), all.end(), n);
    if (it == all.end()) continue;
    const double* p = cols[static_cast<std::size_t>(it - all.begin())];
    table.names.push_back(n);
    table.columns.emplace_back(p + begin, p + end);
  }
  return table;
}

TraceTable RunViews::window(const db::RunRow& row, const std::vector<std::string>& names, std::optional<double> from,
                       std::optional<double> to, const Admit& admit) const {
  if (db::is_terminal_status(row.status)) {
    if (store_.channels(row.id).empty())
      throw ApiError(409, "run " + std::to_string(row.id) + " has no stored trace (it ended " + row.status +
                              " before recording)");
    return stored_trace(row.id, names, from, to, admit);
  }
  auto live = runs_.find(row.id);
  if (!live || live->state() == runs::LiveState::kQueued) {
    if (!live && db::is_terminal_status(store_.get_run(row.id)->status)) return stored_trace(row.id, names, from, to, admit);
    throw ApiError(409, "run " + std::to_string(row.id) + " is queued: no samples yet");
  }
  // Running: what the worker has published so far.
  const std::size_t n = static_cast<std::size_t>(live->published());
  const auto& all = live->channel_names();
  if (all.empty() || all[0] != "t")  // it failed before recording anything
    throw ApiError(409, "run " + std::to_string(row.id) + " has no samples");
  const double* t = live->columns()[0];
  const auto [b, e] = time_window(std::span<const double>(t, n), from, to);
  if (admit) admit(e - b, names.size());
  return live_rows(*live, names, b, e);
}

void RunViews::admit_answer(double read_values, double out_values, LargeSlot& slot) const {
  if (out_values > options_.max_response_values) throw ApiError(413, too_large(out_values, options_.max_response_values));
  if (read_values > options_.large_response_values) take_large(slot);
}

void RunViews::take_large(LargeSlot& slot) const {
  if (slot.count_) return;
  const int max = options_.max_large_responses;
  if (large_responses_.fetch_add(1) >= max) {
    large_responses_.fetch_sub(1);
    throw ApiError(503, "the server is building " + std::to_string(max) +
                            " large trace answers already: retry shortly, or ask for less (from/to, channels, "
                            "max_points)");
  }
  slot.count_ = &large_responses_;
}


}  // namespace pealab::api

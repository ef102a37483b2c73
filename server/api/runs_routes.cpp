// The /api/runs handlers, /api/compare, and the JSON views of a run.
#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <set>
#include <tuple>

#include "api/api.hpp"
#include "api/param_result.hpp"
#include "control/controller.hpp"
#include "experiment/experiment.hpp"
#include "json/json_body.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

const std::string* query_value(const Request& req, const std::string& key) {
  auto it = req.query.find(key);
  return it == req.query.end() ? nullptr : &it->second;
}

std::optional<std::int64_t> query_int(const Request& req, const std::string& key, std::int64_t lo, std::int64_t hi) {
  const std::string* v = query_value(req, key);
  if (!v || v->empty()) return std::nullopt;
  std::int64_t x = 0;
  const auto res = std::from_chars(v->data(), v->data() + v->size(), x);
  if (res.ec != std::errc() || res.ptr != v->data() + v->size() || x < lo || x > hi)
    throw ApiError(400, "expected an integer in [" + std::to_string(lo) + ", " + std::to_string(hi) + "], got '" + *v + "'",
                   key);
  return x;
}

std::optional<double> query_number(const Request& req, const std::string& key) {
  const std::string* v = query_value(req, key);
  if (!v || v->empty()) return std::nullopt;
  double x = 0;
  const auto res = std::from_chars(v->data(), v->data() + v->size(), x);
  if (res.ec != std::errc() || res.ptr != v->data() + v->size() || !std::isfinite(x))
    throw ApiError(400, "expected a finite number (s), got '" + *v + "'", key);
  return x;
}

// api.md: a window with from > to is a 400 naming `to`.
void check_window(std::optional<double> from, std::optional<double> to) {
  if (from && to && *from > *to) {
    std::string a, b;
    append_json_number(a, *from);
    append_json_number(b, *to);
    throw ApiError(400, "empty window: to (" + b + " s) is before from (" + a + " s)", "to");
  }
}

std::vector<std::string> split_list(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i <= s.size()) {
    const auto j = std::min(s.find(',', i), s.size());
    std::string item = s.substr(i, j - i);
    item.erase(0, item.find_first_not_of(' '));
    item.erase(item.find_last_not_of(' ') + 1);
    if (!item.empty()) out.push_back(item);
    i = j + 1;
  }
  return out;
}

Json opt(const std::optional<std::string>& s) { return s ? Json(*s) : Json(nullptr); }

Json parse_stored(const std::optional<std::string>& s) {
  if (!s) return nullptr;
  try {
    return Json::parse(*s);
  } catch (const Json::exception&) {
    return nullptr;
  }
}

// Channels named by ?channels= (else `fallback`, else all), "t" first and once. Unknown names
// are a 400, unless `skip_missing` (compare: runs of different controllers record different
// internals).
std::vector<std::string> pick_channels(const Request& req, const std::vector<std::string>& available,
                                       const std::vector<std::string>& fallback = {}, bool skip_missing = false) {
  std::vector<std::string> asked;
  if (const std::string* v = query_value(req, "channels"); v && !v->empty()) asked = split_list(*v);
  else if (!fallback.empty()) asked = fallback;
  else asked = available;
  std::vector<std::string> out{"t"};
  for (const auto& c : asked) {
    if (c == "t" || std::find(out.begin(), out.end(), c) != out.end()) continue;
    if (std::find(available.begin(), available.end(), c) == available.end()) {
      if (skip_missing) continue;
      std::string list;
      for (const auto& a : available) list += (list.empty() ? "" : ", ") + a;
      throw ApiError(400, "unknown channel '" + c + "' (this run records: " + list + ")", "channels");
    }
    out.push_back(c);
  }
  return out;
}

runs::Pace take_pace(Json& body) {
  auto it = body.find("pace");
  if (it == body.end() || it->is_null()) {
    if (it != body.end()) body.erase(it);
    return runs::Pace::kFast;
  }
  if (!it->is_string() || (*it != "fast" && *it != "realtime"))
    throw ApiError(400, "expected \"fast\" or \"realtime\", got " + it->dump(), "pace");
  const runs::Pace pace = *it == "realtime" ? runs::Pace::kRealtime : runs::Pace::kFast;
  body.erase(it);
  return pace;
}

const std::set<std::string> kStatuses{"queued",  "running",     "completed", "diverged",
                                      "stopped", "failed", "interrupted", "faulted"};

// The trace JSON of api.md: {"id", "channels", "decimated", "n", "columns"}.
std::string trace_json(std::optional<std::int64_t> id, const TraceTable& t) {
  std::string out = "{";
  if (id) out += "\"id\":" + std::to_string(*id) + ",";
  out += "\"channels\":[";
  for (std::size_t i = 0; i < t.names.size(); ++i) {
    if (i) out.push_back(',');
    append_json_string(out, t.names[i]);
  }
  out += "],\"decimated\":";
  out += t.decimated ? "true" : "false";
  out += ",\"n\":" + std::to_string(t.rows()) + ",\"columns\":";
  append_columns_json(out, t);
  out.push_back('}');
  return out;
}

Json events_json(const db::EventPage& page) {
  Json ev = Json::array();
  for (const auto& e : page.events)
    ev.push_back({{"id", e.id}, {"t", e.t ? Json(*e.t) : Json(nullptr)}, {"kind", e.kind},
                  {"payload", parse_stored(e.payload_json)}, {"created_at", e.created_at}});
  return ev;
}

}  // namespace

// ---- views ------------------------------------------------------------------------------------

std::vector<std::string> Api::channel_names(const db::RunRow& row) const {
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
  if (const ControllerInfo* info = find_controller(row.controller))
    for (const auto& sig : info->signals) names.emplace_back(sig.name);
  return names;
}

Json Api::summary(const db::RunRow& r) const {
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
          {"suite_id", r.suite_id ? Json(*r.suite_id) : Json(nullptr)}};
}

Json Api::detail(const db::RunRow& row, bool with_events) const {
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

TraceTable Api::stored_trace(std::int64_t id, const std::vector<std::string>& names, std::optional<double> from,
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
  const auto& tt = t[0].samples;
  table.names.push_back("t");
  table.columns.emplace_back(tt.begin() + static_cast<std::ptrdiff_t>(b), tt.begin() + static_cast<std::ptrdiff_t>(e));
  std::vector<std::string> rest(names.begin() + (names.empty() || names[0] != "t" ? 0 : 1), names.end());
  const std::int64_t rb = base + static_cast<std::int64_t>(b), re = base + static_cast<std::int64_t>(e);
  for (auto& c : store_.load_channels(id, rest, rb, re)) {
    table.names.push_back(c.name);
    table.columns.push_back(std::move(c.samples));
  }
  return table;
}

TraceTable Api::live_rows(const runs::LiveRun& run, const std::vector<std::string>& names, std::size_t begin,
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

TraceTable Api::window(const db::RunRow& row, const std::vector<std::string>& names, std::optional<double> from,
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

namespace {

// Rows that decimation to `max_points` keeps at most (api.md "Decimation").
std::size_t kept_rows(std::size_t rows, std::size_t channels, std::optional<std::int64_t> max_points) {
  if (!max_points) return rows;
  const std::size_t c = channels > 1 ? channels - 1 : 1;
  return std::min(rows, std::max(static_cast<std::size_t>(*max_points), 2 + 2 * c));
}

std::string too_large(double values, double cap) {
  char buf[160];
  std::snprintf(buf, sizeof buf, "the answer would hold %.0f values (samples x channels), more than the %.0f allowed",
                values, cap);
  return std::string(buf) +
         ": narrow the window (from/to), select fewer channels (channels=x,u), or decimate (max_points=N)";
}

}  // namespace

void Api::admit_answer(double read_values, double out_values, LargeSlot& slot) const {
  if (out_values > options_.max_response_values) throw ApiError(413, too_large(out_values, options_.max_response_values));
  if (read_values > options_.large_response_values) slot.take(large_responses_, options_.max_large_responses);
}

void Api::LargeSlot::take(std::atomic<int>& count, int max) {
  if (count_) return;
  if (count.fetch_add(1) >= max) {
    count.fetch_sub(1);
    throw ApiError(503, "the server is building " + std::to_string(max) +
                            " large trace answers already: retry shortly, or ask for less (from/to, channels, "
                            "max_points)");
  }
  count_ = &count;
}


// ---- handlers ---------------------------------------------------------------------------------

Response Api::create_run(const Request& req) const {
  Json body = json::parse_body(req.body);
  if (!body.is_object()) throw ApiError(400, "expected an experiment object, got " + std::string(body.type_name()));
  const bool pace_given = body.contains("pace") && !body["pace"].is_null();
  runs::Pace pace = take_pace(body);
  // Preset resolved, scenario tag reconciled with the config, warnings collected (submission.cpp).
  const Submission sub = prepare_submission(std::move(body), options_.limits, preset_lookup());
  const ExperimentConfig& cfg = sub.config;
  if (cfg.backend.type == "stage") {
    // A stage is driven in real time only: its loop is paced by the wall clock, sample by sample.
    if (pace_given && pace != runs::Pace::kRealtime)
      throw ApiError(400, "a run on a stage is always \"realtime\" (omit pace or say \"realtime\")", "pace");
    pace = runs::Pace::kRealtime;
  }
  if (pace == runs::Pace::kRealtime && cfg.settle + cfg.duration > options_.max_realtime_s) {
    std::string a, b;
    append_json_number(a, cfg.settle + cfg.duration);
    append_json_number(b, options_.max_realtime_s);
    throw ApiError(400, "a realtime run of settle + duration = " + a + " s would hold a worker for longer than the " + b +
                            " s allowed (pealab serve --max-realtime-s); shorten it or run it fast",
                   "duration");
  }
  std::int64_t id = 0;
  try {
    std::vector<std::string> warnings;  // stored with the row: a fast run cannot end before them
    for (const auto& w : sub.warnings) warnings.push_back(w.dump());
    id = runs_.submit(cfg, pace, std::move(warnings));
  } catch (const runs::StageUnavailable& e) {  // busy, e-stopped or held
    auto r = Response::json(409, {{"error", e.what()}, {"field", "backend.name"}, {"stage", e.stage()},
                                  {"run_id", e.run_id() > 0 ? Json(e.run_id()) : Json(nullptr)}});
    return r;
  } catch (const runs::QueueFull& e) {
    auto r = Response::error(503, e.what());
    r.headers.emplace_back("Retry-After", "5");
    return r;
  }
  Json answer = {{"id", id}, {"status", "queued"}, {"scenario", sub.config.scenario}, {"warnings", sub.warnings}};
  if (!sub.preset.empty()) answer["preset"] = sub.preset;
  auto r = Response::json(201, answer);
  r.headers.emplace_back("Location", "/api/runs/" + std::to_string(id));
  return r;
}

Response Api::list_runs(const Request& req) const {
  db::RunFilter f;
  if (auto v = query_value(req, "controller")) f.controller = *v;
  if (auto v = query_value(req, "status"); v && !v->empty()) {
    if (!kStatuses.count(*v))
      throw ApiError(400, "unknown status '" + *v + "' (allowed: queued, running, completed, diverged, stopped, failed, interrupted, faulted)",
                     "status");
    f.status = *v;
  }
  if (auto v = query_value(req, "scenario")) f.scenario = *v;
  if (auto v = query_value(req, "q")) f.q = *v;
  if (auto v = query_value(req, "sort"); v && !v->empty()) {
    const std::string key = (*v)[0] == '-' ? v->substr(1) : *v;
    if (!db::valid_sort_key(key))
      throw ApiError(400, "unknown sort '" + *v + "' (allowed: created_at, name, e_rms, e_rl, e_max; prefix - for descending)",
                     "sort");
    f.sort = *v;
  }
  if (auto v = query_int(req, "suite", 1, INT64_MAX)) f.suite_id = *v;
  f.limit = query_int(req, "limit", 1, 500).value_or(50);
  f.offset = query_int(req, "offset", 0, INT64_MAX / 2).value_or(0);
  const auto page = store_.list_runs(f);
  Json runs = Json::array();
  for (const auto& r : page.runs) runs.push_back(summary(r));
  return Response::json(200, {{"total", page.total}, {"runs", std::move(runs)}});
}

Response Api::get_run(std::int64_t id) const {
  const auto row = store_.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  return Response::json(200, detail(*row, true));
}

Response Api::delete_run(std::int64_t id) const {
  // A queued/running row that no worker holds (its final state could not be stored, e.g. on a
  // full disk) is deleted too; a live one must be stopped first.
  const bool stale = !runs_.find(id);
  switch (store_.remove_run(id, stale)) {
    case db::RemoveResult::kRemoved: {
      Response r;
      r.status = 204;
      r.content_type.clear();
      return r;
    }
    case db::RemoveResult::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
    case db::RemoveResult::kActive:
      throw ApiError(409, "run " + std::to_string(id) + " is " + store_.get_run(id)->status + ": stop it first");
  }
  throw ApiError(500, "unreachable");
}

Response Api::stop_run(std::int64_t id) const {
  // `confirmed`: the run's runner saw the stop within a second (false: its controller does not return).
  const auto answer = runs_.stop_and_wait(id, std::chrono::seconds(1));
  switch (answer.outcome) {
    case runs::RunManager::StopOutcome::kNotFound: throw ApiError(404, "no run " + std::to_string(id));
    case runs::RunManager::StopOutcome::kAlreadyEnded:
      throw ApiError(409, "run " + std::to_string(id) + " already ended (" + store_.get_run(id)->status + ")");
    case runs::RunManager::StopOutcome::kStopping:
      return Response::json(202, {{"id", id}, {"status", "running"}, {"confirmed", answer.confirmed}});
    case runs::RunManager::StopOutcome::kStopped:
      return Response::json(202, {{"id", id}, {"status", "stopped"}, {"confirmed", true}});
  }
  throw ApiError(500, "unreachable");
}

void Api::patch_params(std::int64_t id, const Request& req, http::Respond respond) const {
  Json body;
  try {
    body = json::parse_body(req.body);
  } catch (const json::ConfigError& e) {
    return respond(Response::error(400, e.what(), e.field()));
  }
  runs_.set_params(id, body, [respond](runs::ParamResult r) { respond(Response::json(param_status(r), param_body(r))); });
}

Response Api::events(std::int64_t id, const Request& req) const {
  if (!store_.get_run(id)) throw ApiError(404, "no run " + std::to_string(id));
  const std::int64_t after = query_int(req, "after", 0, INT64_MAX).value_or(0);
  const std::int64_t limit = query_int(req, "limit", 1, 1000).value_or(100);
  const auto page = store_.events_after(id, after, limit);
  Json out = {{"id", id}, {"total", page.total}, {"dropped", page.dropped}, {"events", events_json(page)}};
  // The next page starts after the last event of this one; null when this one is the last.
  out["next_after"] = static_cast<std::int64_t>(page.events.size()) == limit ? Json(page.events.back().id) : Json(nullptr);
  return Response::json(200, out);
}

Response Api::trace(std::int64_t id, const Request& req) const {
  const auto row = store_.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  std::string format = "json";
  if (auto v = query_value(req, "format"); v && !v->empty()) format = *v;
  if (format != "json" && format != "csv" && format != "mat" && format != "mat73")
    throw ApiError(400, "unknown format '" + format + "' (allowed: json, csv, mat, mat73)", "format");
  const auto names = pick_channels(req, channel_names(*row));
  const auto from = query_number(req, "from"), to = query_number(req, "to");
  check_window(from, to);
  const auto max_points = query_int(req, "max_points", 2, 100'000'000);
  LargeSlot slot;  // held until the answer is built
  const Admit admit = [&](std::size_t rows, std::size_t channels) {
    admit_answer(static_cast<double>(rows) * static_cast<double>(channels),
                 static_cast<double>(kept_rows(rows, channels, max_points)) * static_cast<double>(channels), slot);
  };
  TraceTable table = window(*row, names, from, to, admit);
  if (max_points) decimate(table, static_cast<std::size_t>(*max_points));
  // Exports say what they are (run, config, units, metrics); ?meta=false for bare columns.
  TraceMeta meta;
  meta.id = id;
  meta.name = row->name;
  std::replace_if(meta.name.begin(), meta.name.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
  meta.config_json = row->config_json;
  meta.metrics_json = row->metrics_json.value_or("null");
  for (const auto& n : table.names) meta.units.push_back(channel_unit(n));
  const std::string* meta_q = query_value(req, "meta");
  const TraceMeta* with_meta = meta_q && (*meta_q == "false" || *meta_q == "0") ? nullptr : &meta;
  Response r;
  const std::string base = "run-" + std::to_string(id);
  if (format == "json") {
    r.body = trace_json(id, table);
  } else if (format == "csv") {
    r.content_type = "text/csv; charset=utf-8";
    r.body = to_csv(table, with_meta);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + base + ".csv\"");
  } else {
    std::string error;
    auto bytes = to_mat(table, format == "mat73", error, with_meta);
    if (!bytes) throw ApiError(500, "MAT export failed: " + error);
    r.content_type = "application/x-matlab-data";
    r.body = std::move(*bytes);
    r.headers.emplace_back("Content-Disposition", "attachment; filename=\"" + base + ".mat\"");
  }
  return r;
}

Response Api::compare(const Request& req) const {
  const std::string* ids_text = query_value(req, "ids");
  if (!ids_text || ids_text->empty()) throw ApiError(400, "give the runs to compare: ids=1,2,3", "ids");
  std::vector<std::int64_t> ids;
  for (const auto& s : split_list(*ids_text)) {
    std::int64_t id = 0;
    try {
      id = parse_id(s);
    } catch (const ApiError&) {
      throw ApiError(400, "'" + s + "' is not a run id", "ids");
    }
    if (std::find(ids.begin(), ids.end(), id) == ids.end()) ids.push_back(id);
  }
  if (ids.empty() || ids.size() > options_.max_compare)
    throw ApiError(400, "compare 1 to " + std::to_string(options_.max_compare) + " runs", "ids");
  const auto from = query_number(req, "from"), to = query_number(req, "to");
  check_window(from, to);
  const auto max_points = query_int(req, "max_points", 2, 1'000'000).value_or(2000);

  std::vector<db::RunRow> rows;
  for (auto id : ids) {
    auto row = store_.get_run(id);
    if (!row) throw ApiError(404, "no run " + std::to_string(id), "ids");
    rows.push_back(std::move(*row));
  }
  Json runs = Json::array();
  std::vector<Json> metrics;
  for (const auto& r : rows) {
    runs.push_back(detail(r, false));
    metrics.push_back(parse_stored(r.metrics_json));
  }
  // Table 2 layout: one row per metric, one value per run.
  static const std::pair<const char*, const char*> kMetrics[] = {
      {"e_rl", "%"}, {"e_rms", "um"}, {"e_max", "um"}, {"u_rms", "V"}, {"du_max", "V"}, {"stroke", "um"}, {"samples", ""}};
  Json table_rows = Json::array();
  for (const auto& [name, unit] : kMetrics) {
    Json values = Json::object();
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const Json& m = metrics[i];
      values[std::to_string(rows[i].id)] = m.is_object() && m.contains(name) ? m[name] : Json(nullptr);
    }
    table_rows.push_back({{"metric", name}, {"unit", unit}, {"values", std::move(values)}});
  }
  Json head = {{"runs", std::move(runs)}, {"table", {{"rows", std::move(table_rows)}}}};
  std::string out = head.dump();
  out.pop_back();  // reopen the object to append the (large) traces without a DOM
  out += ",\"traces\":{";
  LargeSlot slot;          // held until the answer is built
  double out_values = 0;   // samples x channels of the traces so far
  bool first = true;
  for (const auto& r : rows) {
    if (!first) out.push_back(',');
    first = false;
    append_json_string(out, std::to_string(r.id));
    out.push_back(':');
    try {
      const auto names = pick_channels(req, channel_names(r), {"xd", "x", "e", "u"}, true);
      const Admit admit = [&](std::size_t n, std::size_t channels) {
        const double kept = static_cast<double>(kept_rows(n, channels, max_points)) * static_cast<double>(channels);
        if (out_values + kept > options_.max_response_values)
          throw ApiError(413, too_large(out_values + kept, options_.max_response_values));
        out_values += kept;
        if (static_cast<double>(n) * static_cast<double>(channels) > options_.large_response_values)
          slot.take(large_responses_, options_.max_large_responses);
      };
      TraceTable t = window(r, names, from, to, admit);
      decimate(t, static_cast<std::size_t>(max_points));
      out += trace_json(std::nullopt, t);
    } catch (const ApiError& e) {  // queued, or ended without a trace
      if (e.status() == 413 || e.status() == 503) throw;
      out += "null";
    }
  }
  out += "}}";
  Response res;
  res.body = std::move(out);
  return res;
}

}  // namespace pealab::api

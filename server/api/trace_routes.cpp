// GET /api/runs/{id}/trace (a window of one run's trace as JSON, CSV or MATLAB) and GET
// /api/compare (metrics side by side in the paper's Table 2 layout, with aligned decimated
// traces). Both are large answers: they run on the large-answer pool under the same caps.
#include <algorithm>
#include <cmath>

#include "api/errors.hpp"
#include "api/query.hpp"
#include "api/routes.hpp"
#include "api/run_meta.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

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

// Rows that decimation to `max_points` keeps at most (api.md "Decimation").
std::size_t kept_rows(std::size_t rows, std::size_t channels, std::optional<std::int64_t> max_points) {
  if (!max_points) return rows;
  const std::size_t c = channels > 1 ? channels - 1 : 1;
  return std::min(rows, std::max(static_cast<std::size_t>(*max_points), 2 + 2 * c));
}

Response trace(const Deps& d, std::int64_t id, const Request& req) {
  const auto row = d.store.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  std::string format = "json";
  if (auto v = query_value(req, "format"); v && !v->empty()) format = *v;
  if (format != "json" && format != "csv" && format != "mat" && format != "mat73")
    throw ApiError(400, "unknown format '" + format + "' (allowed: json, csv, mat, mat73)", "format");
  const auto names = pick_channels(req, d.views.channel_names(*row));
  const auto from = query_number(req, "from"), to = query_number(req, "to");
  check_window(from, to);
  const auto max_points = query_int(req, "max_points", 2, 100'000'000);
  RunViews::LargeSlot slot;  // held until the answer is built
  const RunViews::Admit admit = [&](std::size_t rows, std::size_t channels) {
    d.views.admit_answer(static_cast<double>(rows) * static_cast<double>(channels),
                 static_cast<double>(kept_rows(rows, channels, max_points)) * static_cast<double>(channels), slot);
  };
  TraceTable table = d.views.window(*row, names, from, to, admit);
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

Response compare(const Deps& d, const Request& req) {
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
  // Metrics only (traces=false) for many runs; the traces of at most max_compare.
  bool with_traces = true;
  if (const std::string* v = query_value(req, "traces"); v && !v->empty()) {
    if (*v != "true" && *v != "false" && *v != "1" && *v != "0")
      throw ApiError(400, "expected true or false, got '" + v->substr(0, 40) + "'", "traces");
    with_traces = *v == "true" || *v == "1";
  }
  const std::size_t most = with_traces ? d.options.max_compare : kMaxCompareMetrics;
  if (ids.empty() || ids.size() > most)
    throw ApiError(400, "compare 1 to " + std::to_string(most) + " runs" +
                            (with_traces ? " with traces (traces=false: the metrics of up to " +
                                               std::to_string(kMaxCompareMetrics) + ")"
                                         : ""),
                   "ids");
  const auto from = query_number(req, "from"), to = query_number(req, "to");
  check_window(from, to);
  const auto max_points = query_int(req, "max_points", 2, 1'000'000).value_or(2000);

  std::vector<db::RunRow> rows;
  for (auto id : ids) {
    auto row = d.store.get_run(id);
    if (!row) throw ApiError(404, "no run " + std::to_string(id), "ids");
    rows.push_back(std::move(*row));
  }
  Json runs = Json::array();
  std::vector<Json> metrics;
  for (const auto& r : rows) {
    runs.push_back(with_traces ? d.views.detail(r, false) : d.views.summary(r));  // many runs: no configs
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
  if (!with_traces) {
    head["traces"] = Json::object();
    return Response::json(200, head);
  }
  std::string out = head.dump();
  out.pop_back();  // reopen the object to append the (large) traces without a DOM
  out += ",\"traces\":{";
  RunViews::LargeSlot slot;          // held until the answer is built
  double out_values = 0;   // samples x channels of the traces so far
  bool first = true;
  for (const auto& r : rows) {
    if (!first) out.push_back(',');
    first = false;
    append_json_string(out, std::to_string(r.id));
    out.push_back(':');
    try {
      const auto names = pick_channels(req, d.views.channel_names(r), {"xd", "x", "e", "u"}, true);
      const RunViews::Admit admit = [&](std::size_t n, std::size_t channels) {
        const double kept = static_cast<double>(kept_rows(n, channels, max_points)) * static_cast<double>(channels);
        if (out_values + kept > d.options.max_response_values)
          throw ApiError(413, too_large(out_values + kept, d.options.max_response_values));
        out_values += kept;
        if (static_cast<double>(n) * static_cast<double>(channels) > d.options.large_response_values)
          d.views.take_large(slot);
      };
      TraceTable t = d.views.window(r, names, from, to, admit);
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

}  // namespace

void add_trace_routes(Routes& r, const Deps& d) {
  constexpr auto kHeavy = http::Lane::kHeavy;
  r.group("traces", "recorded samples: one run's trace, runs compared");
  r.schema("Trace", schema(R"json({
      "type": "object",
      "properties": {
        "id": {"type": "integer"},
        "channels": {"type": "array", "items": {"type": "string"}},
        "decimated": {"type": "boolean"},
        "n": {"type": "integer"},
        "columns": {
          "type": "object",
          "additionalProperties": {"type": "array", "items": {"type": "number", "nullable": true}}
        }
      }
    })json"));
  r.add(Operation("GET", "/api/runs/{id}/trace", "getRunTrace", "trace samples (full resolution unless max_points)")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .param("channels", schema(R"({"type": "string"})"), "comma-separated channel names; t is always included, first")
          .param("from", schema(R"({"type": "number"})"), "start of the window, run time in s (inclusive)")
          .param("to", schema(R"({"type": "number"})"), "end of the window, run time in s (inclusive)")
          .param("max_points", schema(R"({"type": "integer", "minimum": 2})"), "min/max decimation to at most max(max_points, 2 + 2 C) rows")
          .param("format", schema(R"({"type": "string", "enum": ["json", "csv", "mat", "mat73"], "default": "json"})"), "json, csv, mat (MATLAB v5) or mat73 (MATLAB v7.3)")
          .param("meta", schema(R"({"type": "boolean", "default": true})"), "csv: '# key: value' comment lines first (run id, name, units per channel, config, metrics); mat: a struct `pealab` (run_id, name, channels, units, metrics, config_json, metrics_json). false: bare columns.")
          .returns(200, "trace", ref("Trace"))
          .returns(200, "trace", schema(R"({"type": "string"})"), "text/csv")
          .returns(200, "trace", schema(R"({"type": "string", "format": "binary"})"), "application/x-matlab-data")
          .fails(413, "the answer would hold more than --max-response-values samples x channels: narrow the window, select fewer channels, or decimate")
          .fails(400)
          .fails(404)
          .fails(409)
          .fails(500, "the stored trace does not match its checksum: 'trace of run N channel C is corrupt' (never served)")
            .on(kHeavy),
        sync([&d](const Request& q, const http::PathParams& p) { return trace(d, parse_id(p.at("id")), q); }));
  r.add(Operation("GET", "/api/compare", "compareRuns",
                  "metrics side by side (Table 2 layout) and aligned decimated traces")
          .param("ids", schema(R"({"type": "string"})"), "comma-separated run ids (1 to 20)", true)
          .param("channels", schema(R"({"type": "string"})"), "comma-separated channel names; t is always included, first")
          .param("from", schema(R"({"type": "number"})"), "start of the window, run time in s (inclusive)")
          .param("to", schema(R"({"type": "number"})"), "end of the window, run time in s (inclusive)")
          .param("max_points", schema(R"({"type": "integer", "minimum": 2, "default": 2000})"), "rows per run trace")
          .param("traces", schema(R"({"type": "boolean", "default": true})"),
                 "false: the metrics only (runs as summaries, traces empty), of up to max_compare_metrics runs (GET /api/limits)")
          .returns(200, "comparison", schema(R"json({
            "type": "object",
            "properties": {
              "runs": {"type": "array", "items": {"$ref": "#/components/schemas/RunDetail"}},
              "table": {
                "type": "object",
                "properties": {
                  "rows": {
                    "type": "array",
                    "items": {
                      "type": "object",
                      "properties": {
                        "metric": {"type": "string"},
                        "unit": {"type": "string"},
                        "values": {"type": "object", "additionalProperties": {"type": "number", "nullable": true}}
                      }
                    }
                  }
                }
              },
              "traces": {
                "type": "object",
                "additionalProperties": {"type": "object", "allOf": [{"$ref": "#/components/schemas/Trace"}], "nullable": true}
              }
            }
          })json"))
          .fails(413, "the answer would hold more than --max-response-values samples x channels: narrow the window, select fewer channels, or decimate")
          .fails(400)
          .fails(404)
            .on(kHeavy),
        sync([&d](const Request& q, const http::PathParams&) { return compare(d, q); }));
}

}  // namespace pealab::api

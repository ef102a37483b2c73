// GET /api/runs/{id}/frf?input=xd&output=x: the frequency response of a stored run (Welch H1, or
// whole periods without a window for a declared periodic multisine; core/signal/frf), and
// GET /api/runs/{id}/loop: the loop measured by the run's probe (core/signal/loop_response).
#include <cmath>

#include "api/errors.hpp"
#include "api/frequency_answers.hpp"
#include "api/routes.hpp"
#include "experiment/experiment.hpp"
#include "json/experiment_json.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Request;
using http::Response;

namespace {

const std::string* query(const Request& q, const char* k) {
  auto it = q.query.find(k);
  return it == q.query.end() ? nullptr : &it->second;
}

double query_number(const Request& q, const char* k, double def, double lo, double hi) {
  const std::string* v = query(q, k);
  if (!v) return def;
  char* end = nullptr;
  const double x = std::strtod(v->c_str(), &end);
  if (v->empty() || *end != '\0' || !std::isfinite(x) || x < lo || x > hi)
    throw ApiError(400, std::string(k) + ": expected a number in [" + std::to_string(lo) + ", " + std::to_string(hi) + "]", k);
  return x;
}

// from, to, segment, f_max, method: the window and estimator of both answers.
ResponseQuery response_query(const Request& q, double fs) {
  ResponseQuery r;
  r.from = query_number(q, "from", r.from, -1e6, 1e6);
  r.to = query_number(q, "to", 1e6, -1e6, 1e6);
  if (r.to <= r.from) throw ApiError(400, "to: must be after from", "to");
  const auto s = static_cast<std::size_t>(query_number(q, "segment", 0, 0, 1 << 20));
  if (s != 0 && (s < 8 || (s & (s - 1)) != 0)) throw ApiError(400, "segment: expected a power of two >= 8 (or 0: automatic)", "segment");
  r.segment = s;
  r.f_max = query_number(q, "f_max", fs / 2, 0.0, 1e9);
  if (const std::string* m = query(q, "method")) {
    if (*m != "auto" && *m != "welch" && *m != "periodic")
      throw ApiError(400, "method: expected auto, welch or periodic, got '" + *m + "'", "method");
    r.method = *m;
  }
  return r;
}

// The stored config, or nullopt when it no longer parses (a run of an older version).
std::optional<ExperimentConfig> stored_config(const db::RunRow& row) {
  try {
    json::ParseLimits lim;
    lim.max_values = 1e300;
    lim.max_work = 1e300;
    const auto j = Json::parse(row.config_json);
    if (j.contains("backend") && j["backend"].value("type", "") == "stage") lim.stages = {j["backend"].value("name", "")};
    return json::parse_experiment(j, lim);
  } catch (const std::exception&) {
    return std::nullopt;
  }
}

void check_channels(const std::vector<db::ChannelInfo>& stored, std::initializer_list<std::pair<std::string, const char*>> want) {
  for (const auto& [name, field] : want) {
    bool found = false;
    std::string list;
    for (const auto& c : stored) {
      found = found || c.name == name;
      list += (list.empty() ? "" : ", ") + c.name;
    }
    if (!found || name == "t") throw ApiError(400, "unknown channel '" + name + "' (recorded: " + list + ")", field);
  }
}

Response frf(const Deps& d, std::int64_t id, const Request& q) {
  const auto row = d.store.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  const auto stored = d.store.channels(id);
  if (stored.empty()) throw ApiError(409, "run " + std::to_string(id) + " has no stored trace (a frequency response needs one)");
  const std::string input = query(q, "input") ? *query(q, "input") : "xd";
  const std::string output = query(q, "output") ? *query(q, "output") : "x";
  check_channels(stored, {{input, "input"}, {output, "output"}});
  const double fs = 1.0 / row->dt;
  const auto rq = response_query(q, fs);
  const auto table = d.views.stored_trace(id, {"t", input, output, "u"}, std::nullopt, std::nullopt);
  auto col = [&](const std::string& name) -> std::span<const double> {
    for (std::size_t i = 0; i < table.names.size(); ++i)
      if (table.names[i] == name) return table.columns[i];
    return {};
  };
  if (col(input).empty() || col(output).empty()) throw ApiError(409, "run " + std::to_string(id) + " lost a channel");
  Json out;
  try {
    out = frf_answer(stored_config(*row), input, fs, {col("t"), col(input), col(output), col("u")}, rq);
  } catch (const BadQuery& e) {
    throw ApiError(400, e.what(), e.field);
  }
  out["id"] = id;
  out["input"] = input;
  out["output"] = output;
  return Response::json(200, out);
}

Response loop(const Deps& d, std::int64_t id, const Request& q) {
  const auto row = d.store.get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  const auto cfg = stored_config(*row);
  if (!cfg) throw ApiError(409, "run " + std::to_string(id) + ": its config cannot be read back (a loop answer needs its probe)");
  if (!cfg->excitation.enabled())
    throw ApiError(409, "run " + std::to_string(id) +
                            " has no probe: run it with \"excitation\": {\"at\": \"u\" | \"y\", \"signal\": {...}} to measure its loop");
  const auto stored = d.store.channels(id);
  if (stored.empty()) throw ApiError(409, "run " + std::to_string(id) + " has no stored trace (a loop answer needs one)");
  auto rq = response_query(q, 1.0 / cfg->dt);
  if (!query(q, "from")) rq.from = cfg->metrics.from;  // default: the run's metrics window
  if (!query(q, "to")) rq.to = std::isfinite(cfg->metrics.to) ? cfg->metrics.to : cfg->duration;
  const auto table = d.views.stored_trace(id, {"t", Experiment::kProbeChannel, "u", "x"}, std::nullopt, std::nullopt);
  if (table.names.size() < 4) throw ApiError(409, "run " + std::to_string(id) + " lost a channel");
  Json out;
  try {
    out = loop_answer(*cfg, {table.columns[0], table.columns[1], table.columns[3], table.columns[2]}, rq);
  } catch (const BadQuery& e) {
    if (e.field.empty()) throw ApiError(409, e.what());
    throw ApiError(400, e.what(), e.field);
  }
  out["id"] = id;
  return Response::json(200, out);
}

template <class F>
http::Handler handler(const Deps& d, F f) {
  return [&d, f](const Request& q, const http::PathParams& p, http::Respond respond) {
    Response res;
    try {
      res = f(d, parse_id(p.at("id")), q);
    } catch (const ApiError& e) {
      res = Response::error(e.status(), e.what(), e.field());
    } catch (const std::exception& e) {
      res = Response::error(500, std::string("internal error: ") + e.what());
    }
    respond(std::move(res));
  };
}

// What every FRF-like answer carries beside its bins: the window, the rail warning.
Json window_schema() {
  return schema(R"json({"type": "object", "properties": {"from": {"type": "number"}, "to": {"type": "number"}, "samples": {"type": "integer"}, "periods": {"type": "integer"}}})json");
}
Json warnings_schema() {
  return schema(R"json({"type": "array", "items": {"type": "object", "properties": {"code": {"type": "string"}, "message": {"type": "string"}, "dac_rail_fraction": {"type": "number"}}}, "description": "saturated: more than 1 % of the analysed samples at a DAC rail"})json");
}

}  // namespace

void add_frf_route(Routes& r, const Deps& d) {
  r.group("traces", "");
  r.schema("FrequencyBins", schema(R"json({"type": "object", "properties": {"f": {"type": "array", "items": {"type": "number"}}, "mag_db": {"type": "array", "items": {"type": "number"}}, "phase_deg": {"type": "array", "items": {"type": "number"}}, "coherence": {"type": "array", "items": {"type": "number"}}, "valid": {"type": "array", "items": {"type": "boolean"}, "description": "false where the input PSD is below 1e-3 of the band's peak or fewer than 4 averages carry excitation"}, "averages": {"type": "array", "items": {"type": "integer"}, "description": "Welch segments or periods carrying excitation at the bin"}, "input_psd": {"type": "array", "items": {"type": "number"}, "description": "one-sided PSD of the input (unit^2/Hz)"}}})json"));
  r.schema("LoopMargins", schema(R"json({"type": "object", "description": "allmargin-style margins of the measured loop L = T/S (null where there is no crossing among the valid bins)", "properties": {"gm_db": {"type": "number", "nullable": true}, "pm_deg": {"type": "number", "nullable": true}, "ms_db": {"type": "number", "nullable": true, "description": "20 log10 max |S| over the valid bins"}, "mt_db": {"type": "number", "nullable": true}, "f_crossover": {"type": "number", "nullable": true}, "f_ms": {"type": "number", "nullable": true}, "f_gm": {"type": "number", "nullable": true}}})json"));
  Json frf_answer = schema(R"json({"id": {"type": "integer"}, "input": {"type": "string"}, "output": {"type": "string"}, "fs": {"type": "number"}, "f": {"type": "array", "items": {"type": "number"}}, "mag_db": {"type": "array", "items": {"type": "number"}}, "phase_deg": {"type": "array", "items": {"type": "number"}}, "coherence": {"type": "array", "items": {"type": "number"}}, "valid": {"type": "array", "items": {"type": "boolean"}, "description": "false where the input PSD is below 1e-3 of the band's peak or fewer than 4 averages carry excitation"}, "averages": {"type": "array", "items": {"type": "integer"}, "description": "Welch segments or periods carrying excitation at the bin"}, "input_psd": {"type": "array", "items": {"type": "number"}, "description": "one-sided PSD of the input (unit^2/Hz)"}, "method": {"type": "string", "enum": ["welch", "periodic"]}, "segment": {"type": "integer"}, "dac_rail_fraction": {"type": "number", "nullable": true}})json");
  frf_answer["window"] = window_schema();
  frf_answer["warnings"] = warnings_schema();
  r.add(Operation("GET", "/api/runs/{id}/frf", "getRunFrf",
                  "frequency response of a stored run: Welch H1, or over whole periods without a window for a multisine that declares its period; every bin with its averages, input PSD and validity")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .param("input", schema(R"json({"type": "string", "default": "xd"})json"), "input channel")
          .param("output", schema(R"json({"type": "string", "default": "x"})json"), "output channel")
          .param("from", schema(R"json({"type": "number", "default": 0})json"), "s, start of the analysed record")
          .param("to", schema(R"json({"type": "number"})json"), "s, end of the analysed record (default: the end of the run)")
          .param("segment", schema(R"json({"type": "integer"})json"), "Welch segment, a power of two; 0 = automatic")
          .param("f_max", schema(R"json({"type": "number"})json"), "Hz, highest bin reported")
          .param("method", schema(R"json({"type": "string", "enum": ["auto", "welch", "periodic"], "default": "auto"})json"), "auto: over whole periods when the reference (or, for input exc, the probe) declares its period, else Welch")
          .returns(200, "frequency response", Json{{"type", "object"}, {"properties", frf_answer}})
          .fails(400)
          .fails(404)
          .fails(409),
        handler(d, frf));
  Json loop_answer = schema(R"json({"id": {"type": "integer"}, "at": {"type": "string", "enum": ["u", "y"]}, "method": {"type": "string"}, "fs": {"type": "number"}, "dac_rail_fraction": {"type": "number", "nullable": true}})json");
  for (const char* k : {"S", "T", "PS", "KS"}) loop_answer[k] = ref("FrequencyBins");
  loop_answer["margins"] = ref("LoopMargins");
  loop_answer["window"] = window_schema();
  loop_answer["warnings"] = warnings_schema();
  r.add(Operation("GET", "/api/runs/{id}/loop", "getRunLoop",
                  "the loop measured by the run's probe (experiment field excitation): S, T and PS (probe at u) or KS (probe at y) on the probe's bins, and the margins")
          .path_param("id", schema(R"({"type": "integer", "minimum": 1})"), "run id")
          .param("from", schema(R"json({"type": "number"})json"), "s (default: the run's metrics.from)")
          .param("to", schema(R"json({"type": "number"})json"), "s (default: metrics.to)")
          .param("segment", schema(R"json({"type": "integer"})json"), "Welch segment for a probe that is not periodic; 0 = automatic")
          .param("f_max", schema(R"json({"type": "number"})json"), "Hz")
          .param("method", schema(R"json({"type": "string", "enum": ["auto", "welch", "periodic"], "default": "auto"})json"), "auto: whole periods for a periodic probe, else Welch")
          .returns(200, "the measured loop", Json{{"type", "object"}, {"properties", loop_answer}})
          .fails(400)
          .fails(404)
          .fails(409),
        handler(d, loop));
}

}  // namespace pealab::api

#include "api/frf_route.hpp"

#include <cmath>

#include "api/api.hpp"
#include "api/frequency_answers.hpp"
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

Response frf(const Api& api, std::int64_t id, const Request& q) {
  const auto row = api.store().get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  const auto stored = api.store().channels(id);
  if (stored.empty()) throw ApiError(409, "run " + std::to_string(id) + " has no stored trace (a frequency response needs one)");
  const std::string input = query(q, "input") ? *query(q, "input") : "xd";
  const std::string output = query(q, "output") ? *query(q, "output") : "x";
  check_channels(stored, {{input, "input"}, {output, "output"}});
  const double fs = 1.0 / row->dt;
  const auto rq = response_query(q, fs);
  const auto table = api.stored_trace(id, {"t", input, output, "u"}, std::nullopt, std::nullopt);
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

Response loop(const Api& api, std::int64_t id, const Request& q) {
  const auto row = api.store().get_run(id);
  if (!row) throw ApiError(404, "no run " + std::to_string(id));
  const auto cfg = stored_config(*row);
  if (!cfg) throw ApiError(409, "run " + std::to_string(id) + ": its config cannot be read back (a loop answer needs its probe)");
  if (!cfg->excitation.enabled())
    throw ApiError(409, "run " + std::to_string(id) +
                            " has no probe: run it with \"excitation\": {\"at\": \"u\" | \"y\", \"signal\": {...}} to measure its loop");
  const auto stored = api.store().channels(id);
  if (stored.empty()) throw ApiError(409, "run " + std::to_string(id) + " has no stored trace (a loop answer needs one)");
  auto rq = response_query(q, 1.0 / cfg->dt);
  if (!query(q, "from")) rq.from = cfg->metrics.from;  // default: the run's metrics window
  if (!query(q, "to")) rq.to = std::isfinite(cfg->metrics.to) ? cfg->metrics.to : cfg->duration;
  const auto table = api.stored_trace(id, {"t", Experiment::kProbeChannel, "u", "x"}, std::nullopt, std::nullopt);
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
void add_get(http::Router& r, const Api& api, const char* path, F f) {
  r.add("GET", path, [&api, f](const Request& q, const http::PathParams& p, http::Respond respond) {
    Response res;
    try {
      res = f(api, parse_id(p.at("id")), q);
    } catch (const ApiError& e) {
      res = Response::error(e.status(), e.what(), e.field());
    } catch (const std::exception& e) {
      res = Response::error(500, std::string("internal error: ") + e.what());
    }
    respond(std::move(res));
  });
}

}  // namespace

void add_frf_route(http::Router& r, const Api& api) {
  add_get(r, api, "/api/runs/{id}/frf", frf);
  add_get(r, api, "/api/runs/{id}/loop", loop);
}

}  // namespace pealab::api

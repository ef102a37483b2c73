// GET /api/limits: the bounds on what one request may cost, in one table. The same ApiOptions
// fields are what the JSON edge (json::parse_experiment, create_run, trace, compare) checks
// against, so the table cannot drift from the checks.
#include "api/api.hpp"

namespace pealab::api {

using Json = nlohmann::json;
using http::Response;

Response Api::limits() const {
  struct Row {
    const char* name;
    double value;
    const char* unit;
    const char* flag;
    const char* field;  // the JSON path a 400 names
    const char* help;
  };
  const Row rows[] = {
      {"max_values", options_.limits.max_values, "values", "--max-values", "duration",
       "samples x channels of one run ((settle + duration)/dt x channels; 8 bytes each in memory)"},
      {"max_work", options_.limits.max_work, "substeps", "--max-work", "duration | dt",
       "samples x RK4 substeps of one run (CPU time; the stage's fastest pole at dt sets the substeps)"},
      {"max_realtime_s", options_.max_realtime_s, "s", "--max-realtime-s", "duration",
       "settle + duration of one realtime run (a worker is held for that long)"},
      {"max_response_values", options_.max_response_values, "values", "--max-response-values", "",
       "samples x channels of one trace or compare answer (413 beyond)"},
      {"large_response_values", options_.large_response_values, "values", "", "",
       "answers reading more than this are built at most max_large_responses at a time (503 beyond)"},
      {"max_large_responses", static_cast<double>(options_.max_large_responses), "answers", "", "", ""},
      {"max_compare", static_cast<double>(options_.max_compare), "runs", "", "ids", "runs in one /api/compare"},
      {"max_events", static_cast<double>(options_.max_events), "events", "--max-events", "",
       "param and warning events stored per run (more are counted in events_dropped)"},
  };
  Json out = Json::object();
  for (const auto& r : rows)
    out[r.name] = {{"value", r.value}, {"unit", r.unit}, {"flag", r.flag}, {"field", r.field}, {"help", r.help}};
  return Response::json(200, out);
}

}  // namespace pealab::api

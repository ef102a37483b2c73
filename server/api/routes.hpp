#pragma once
// Every resource of the REST API as one add_X_routes(routes, deps) function, each in its own
// file next to its handlers; `deps` is what the handlers may use, built by `pealab serve`.
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "api/options.hpp"
#include "api/route_table.hpp"
#include "api/run_views.hpp"
#include "db/run_store.hpp"
#include "runs/run_manager.hpp"

namespace pealab::studies {
class StudyManager;
class TuneManager;
}  // namespace pealab::studies

namespace pealab::api {

/// The outcome of a reload of the admin's stages and plugins (`pealab serve` makes it: it knows
/// the files it was started with): the status to answer and its JSON body.
struct ReloadOutcome {
  unsigned status = 200;
  nlohmann::json body;
};

/// What the handlers use: the store, the run manager and the views over them, the options, and
/// the study and tuning managers (null: their routes are not added).
struct Deps {
  Deps(db::RunStore& s, runs::RunManager& r, ApiOptions o, studies::StudyManager* st = nullptr,
       studies::TuneManager* tu = nullptr)
      : store(s), runs(r), options(std::move(o)), views(s, r, options), studies(st), tune(tu) {}
  Deps(const Deps&) = delete;
  Deps& operator=(const Deps&) = delete;

  db::RunStore& store;
  runs::RunManager& runs;
  const ApiOptions options;
  RunViews views;
  studies::StudyManager* studies;
  studies::TuneManager* tune;
  /// POST /api/admin/reload (null: the route is not added). Set before lab_routes().
  std::function<ReloadOutcome()> reload;

  /// options.limits with the stage names as configured now (a reload may change them).
  json::ParseLimits parse_limits() const {
    json::ParseLimits l = options.limits;
    if (const auto* reg = runs.stages()) l.stages = reg->names();
    return l;
  }
};

/// Health, version, limits, the schema of experiments (system_routes.cpp).
void add_system_routes(Routes& r, const Deps& d);
/// Controllers, the plant, the paper's scenarios (catalog_routes.cpp).
void add_catalog_routes(Routes& r, const Deps& d);
/// Runs: create, list, detail, delete, stop, live parameters, events, the stream, validate (runs_routes.cpp).
void add_run_routes(Routes& r, const Deps& d);
/// A run's trace and the comparison of runs (trace_routes.cpp).
void add_trace_routes(Routes& r, const Deps& d);
/// A stored run's frequency response (frf_route.cpp).
void add_frf_route(Routes& r, const Deps& d);
/// The admin's stages and the emergency stop (stages_routes.cpp).
void add_stage_routes(Routes& r, const Deps& d);
/// The paper suite (suites_routes.cpp).
void add_suite_routes(Routes& r, const Deps& d);
/// Named gain presets (gain_presets_routes.cpp).
void add_gain_preset_routes(Routes& r, const Deps& d);
/// Studies (studies_routes.cpp; only with a study manager).
void add_study_routes(Routes& r, const Deps& d);
/// Tuning jobs (tune_routes.cpp; only with a tuning manager).
void add_tune_routes(Routes& r, const Deps& d);
/// Reload of the admin's stages and plugins (admin_routes.cpp; only with Deps::reload).
void add_admin_routes(Routes& r, const Deps& d);

/// Every resource above, in the document's order.
Routes lab_routes(const Deps& d);

/// Writer side of the suites: when `run_id` was the last run of its suite to finish and every
/// run has a result, evaluates the suite and caches it (RunManager::set_on_stored).
void cache_suite_if_complete(db::RunStore& store, std::int64_t run_id);

/// Throws ApiError 400 naming `field` unless `v` is a gain preset name a user may save: 1-80
/// characters of letters, digits, space and _ . + - (no leading/trailing space), not a built-in.
void check_preset_name(const nlohmann::json& v, const std::string& field);

}  // namespace pealab::api

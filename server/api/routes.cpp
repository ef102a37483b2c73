#include "api/routes.hpp"

namespace pealab::api {

Routes lab_routes(const Deps& d) {
  Routes r;
  add_system_routes(r, d);
  add_catalog_routes(r, d);
  add_run_routes(r, d);
  add_trace_routes(r, d);
  add_frf_route(r, d);
  add_stage_routes(r, d);
  add_suite_routes(r, d);
  add_gain_preset_routes(r, d);
  if (d.studies) add_study_routes(r, d);
  if (d.tune) add_tune_routes(r, d);
  if (d.reload) add_admin_routes(r, d);
  return r;
}

}  // namespace pealab::api

#include "api/param_result.hpp"

namespace pealab::api {

unsigned param_status(const runs::ParamResult& r) noexcept {
  using O = runs::ParamResult::Outcome;
  switch (r.outcome) {
    case O::kApplied: return 200;
    case O::kInvalid: return 400;
    case O::kNotFound: return 404;
    case O::kNotRunning: return 409;
    case O::kBusy: return 429;
  }
  return 500;
}

nlohmann::json param_body(const runs::ParamResult& r) {
  if (r.outcome == runs::ParamResult::Outcome::kApplied) return {{"applied", r.applied}, {"t", r.t}};
  nlohmann::json body = {{"error", r.message}};
  if (!r.field.empty()) body["field"] = r.field;
  return body;
}

}  // namespace pealab::api

#include "studies/study_runner.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <stdexcept>

#include "experiment/experiment.hpp"
#include "json/diagnostics_json.hpp"
#include "json/experiment_json.hpp"
#include "suite/parallel.hpp"

namespace pealab::studies {

PointResult run_point(const json::Study& study, std::size_t k) {
  PointResult r;
  r.index = k;
  r.point = study.point(k);
  try {
    Experiment exp(study.experiment(k), Recording::kMetricsOnly);  // no trace: metrics on line
    exp.run();
    r.steps = exp.steps_done();
    if (const char* fault = exp.controller().fault()) {
      // A plugin that threw: the point failed with the plugin's own words (not as a divergence).
      r.status = "failed";
      r.reason = fault;
      r.metrics = nullptr;
      return r;
    }
    r.status = to_string(exp.status());
    r.metrics = json::result_metrics(exp);  // equal to what `pealab run` reports
    if (exp.status() == RunStatus::kDiverged) r.reason = exp.divergence_reason();
  } catch (const std::exception& e) {  // building or running the point threw (a plugin's create or reset)
    r.status = "failed";
    r.reason = e.what();
    r.metrics = nullptr;
  } catch (...) {
    r.status = "failed";
    r.reason = "the point's run threw an exception that is not a std::exception";
    r.metrics = nullptr;
  }
  return r;
}

std::vector<PointResult> run_points(const json::Study& study, std::size_t begin, std::size_t end, const RunOptions& o) {
  if (end > study.size() || begin > end) throw std::out_of_range("run_points: range outside the study");
  std::vector<PointResult> out(end - begin);
  std::atomic<std::size_t> done{0};
  suite::parallel_for(out.size(), suite::worker_count(o.threads), [&](std::size_t i) {
    const std::size_t k = begin + i;
    if (o.cancel && o.cancel->load(std::memory_order_relaxed)) {
      out[i].index = k;
      out[i].point = study.point(k);
      out[i].status = "stopped";
      out[i].metrics = nullptr;
    } else {
      out[i] = run_point(study, k);
    }
    const std::size_t n = done.fetch_add(1) + 1;
    if (o.progress) o.progress(n);
  });
  return out;
}

namespace {

// What a point that ran reports is result_metrics' shape: its names (from the same to_json, so
// the two cannot drift apart), each a magnitude (a non-negative number, null where it was not
// finite), `samples` a count, the diagnostics' shares in [0, 1] and their warnings strings.
std::string metrics_problem(const nlohmann::json& m) {
  static const nlohmann::json shape = [] {
    nlohmann::json s = json::to_json(Metrics{});
    s["diagnostics"] = json::to_json(RunDiagnostics{});
    return s;
  }();
  const auto names = [](const nlohmann::json& o) {
    std::string list;
    for (auto it = o.begin(); it != o.end(); ++it) list += (list.empty() ? "" : ", ") + it.key();
    return list;
  };
  const auto same_names = [&](const nlohmann::json& got, const nlohmann::json& want, const std::string& what) {
    if (!got.is_object()) return what + " is not an object";
    for (auto it = want.begin(); it != want.end(); ++it)
      if (!got.contains(it.key())) return what + " has no \"" + it.key() + "\" (a point's " + what + ": " + names(want) + ")";
    for (auto it = got.begin(); it != got.end(); ++it)
      if (!want.contains(it.key()))
        return what + " has an unknown \"" + it.key().substr(0, 40) + "\" (a point's " + what + ": " + names(want) + ")";
    return std::string();
  };
  const auto magnitude = [](const nlohmann::json& v, const std::string& name, double max) -> std::string {
    if (v.is_null()) return {};
    if (!v.is_number() || !(v.get<double>() >= 0.0 && v.get<double>() <= max))
      return "metric \"" + name + "\" is " + v.dump().substr(0, 40) +
             (max < 2.0 ? "; expected a share in [0, 1] or null" : "; expected a non-negative number or null");
    return {};
  };
  if (std::string why = same_names(m, shape, "metrics"); !why.empty()) return why;
  for (auto it = m.begin(); it != m.end(); ++it) {
    if (it.key() == "diagnostics") continue;
    if (it.key() == "samples") {
      if (!it->is_number_unsigned()) return "metric \"samples\" is " + it->dump().substr(0, 40) + "; expected a count";
    } else if (std::string why = magnitude(*it, it.key(), HUGE_VAL); !why.empty()) {
      return why;
    }
  }
  const auto& d = m["diagnostics"];
  if (std::string why = same_names(d, shape["diagnostics"], "diagnostics"); !why.empty()) return why;
  for (auto it = d.begin(); it != d.end(); ++it) {
    const std::string name = "diagnostics." + it.key();
    std::string why;
    if (it.key() == "samples") {
      if (!it->is_number_unsigned()) why = "metric \"" + name + "\" is " + it->dump().substr(0, 40) + "; expected a count";
    } else if (it.key() == "warnings") {
      if (!it->is_array() || !std::all_of(it->begin(), it->end(), [](const nlohmann::json& w) { return w.is_string(); }))
        why = "metric \"" + name + "\" is not an array of strings";
    } else {
      why = magnitude(*it, name, it.key().ends_with("_fraction") ? 1.0 : HUGE_VAL);
    }
    if (!why.empty()) return why;
  }
  return {};
}

}  // namespace

nlohmann::json to_json(const PointResult& r) {
  nlohmann::json j = {{"index", r.index}, {"point", r.point}, {"status", r.status}, {"metrics", r.metrics}};
  if (!r.reason.empty()) j["reason"] = r.reason;
  return j;
}

PointResult point_from_json(const nlohmann::json& j) {
  if (!j.is_object()) throw std::runtime_error("a run entry is not an object");
  for (auto it = j.begin(); it != j.end(); ++it)
    if (it.key() != "index" && it.key() != "point" && it.key() != "status" && it.key() != "metrics" && it.key() != "reason")
      throw std::runtime_error("a run entry has an unknown field \"" + it.key().substr(0, 40) + "\"");
  for (const char* k : {"index", "point", "status", "metrics"})
    if (!j.contains(k)) throw std::runtime_error(std::string("a run entry has no \"") + k + "\"");
  PointResult r;
  if (!j["index"].is_number_unsigned()) throw std::runtime_error("a run entry's \"index\" is not a point index");
  r.index = j["index"].get<std::size_t>();
  if (!j["point"].is_object()) throw std::runtime_error("run " + std::to_string(r.index) + ": \"point\" is not an object");
  r.point = j["point"];
  if (!j["status"].is_string()) throw std::runtime_error("run " + std::to_string(r.index) + ": \"status\" is not a string");
  r.status = j["status"].get<std::string>();
  const bool ran = r.status == "completed" || r.status == "diverged";
  if (!ran && r.status != "failed" && r.status != "stopped")
    throw std::runtime_error("run " + std::to_string(r.index) + ": unknown status \"" + r.status.substr(0, 40) +
                             "\" (allowed: completed, diverged, failed, stopped)");
  r.metrics = j["metrics"];
  if (ran) {
    // The figures of a point that ran: numbers (null where not finite), a few small objects at most.
    if (!r.metrics.is_object() || r.metrics.empty())
      throw std::runtime_error("run " + std::to_string(r.index) + ": " + r.status + " without metrics");
    for (auto it = r.metrics.begin(); it != r.metrics.end(); ++it)
      if (it->is_string() || it->is_array())
        throw std::runtime_error("run " + std::to_string(r.index) + ": metric \"" + it.key().substr(0, 40) +
                                 "\" is not a number");
    if (r.metrics.dump().size() > 16384)
      throw std::runtime_error("run " + std::to_string(r.index) + ": metrics larger than 16 KiB");
    if (const std::string why = metrics_problem(r.metrics); !why.empty())
      throw std::runtime_error("run " + std::to_string(r.index) + ": " + why);
  } else if (!r.metrics.is_null()) {
    throw std::runtime_error("run " + std::to_string(r.index) + ": " + r.status + " with metrics");
  }
  if (j.contains("reason")) {
    if (!j["reason"].is_string() || j["reason"].get<std::string>().size() > 2000)
      throw std::runtime_error("run " + std::to_string(r.index) + ": \"reason\" is not a string of at most 2000 bytes");
    r.reason = j["reason"].get<std::string>();
  }
  if (r.status == "failed" && r.reason.empty())
    throw std::runtime_error("run " + std::to_string(r.index) + ": failed without a reason");
  return r;
}

std::string spec_digest(const nlohmann::ordered_json& spec) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (unsigned char c : spec.dump()) {
    h ^= c;
    h *= 0x100000001b3ull;
  }
  char buf[17];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(h));
  return buf;
}

}  // namespace pealab::studies

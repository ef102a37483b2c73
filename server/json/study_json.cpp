#include "json/study_json.hpp"

#include <cmath>
#include <limits>
#include <sstream>

#include "json/fields.hpp"
#include "json/json_body.hpp"

namespace pealab::json {

using nlohmann::json;

namespace {

// A path segment: a key, optionally followed by [index] ("disturbances[0]").
struct Segment {
  std::string key;
  long index = -1;
};

std::vector<Segment> split_path(const std::string& path, const std::string& field) {
  std::vector<Segment> out;
  std::size_t start = 0;
  if (path.empty() || path.size() > 200) throw ConfigError(field, "expected a dotted config path such as reference.frequency");
  while (start <= path.size()) {
    const std::size_t dot = path.find('.', start);
    std::string part = path.substr(start, dot == std::string::npos ? std::string::npos : dot - start);
    Segment s;
    if (const auto lb = part.find('['); lb != std::string::npos) {
      if (part.back() != ']' || lb + 2 > part.size() - 1)
        throw ConfigError(field, "bad index in path segment '" + part + "' (expected key[N])");
      const std::string digits = part.substr(lb + 1, part.size() - lb - 2);
      for (char c : digits)
        if (c < '0' || c > '9') throw ConfigError(field, "bad index in path segment '" + part + "' (expected key[N])");
      s.index = std::stol(digits);
      part = part.substr(0, lb);
    }
    if (part.empty()) throw ConfigError(field, "empty segment in path '" + path + "'");
    s.key = part;
    out.push_back(s);
    if (dot == std::string::npos) break;
    start = dot + 1;
  }
  return out;
}

std::string show_point(const json& point) {
  std::string s = point.dump();
  if (s.size() > 160) s = s.substr(0, 157) + "...";
  return s;
}

double number_in(const json& v, const std::string& field, double lo, double hi) {
  if (!v.is_number()) throw ConfigError(field, "expected a number, got " + (v.is_string() ? v.dump() : std::string(v.type_name())));
  const double x = v.get<double>();
  if (!std::isfinite(x) || x < lo || x > hi) {
    std::ostringstream os;
    os.precision(10);
    os << x << " is out of range; allowed [" << lo << ", " << hi << "]";
    throw ConfigError(field, os.str());
  }
  return x;
}


// Points run many at once on the simulator, metrics only: a stage (hardware, one run at a time,
// admin-configured) is never a study's backend. Checked on the base and on every point's config.
void check_simulated(const json& experiment, const std::string& prefix) {
  const json* b = find_path(experiment, "backend.type");
  if (b && b->is_string() && b->get<std::string>() != "sim")
    throw ConfigError(prefix + "backend.type",
                      "a study runs its points on the simulated stage (\"sim\"), many at once and metrics only; got " +
                          b->dump() + " (run a configured stage with POST /api/runs or `pealab run`)");
}

// Field path of one axis in the spec: grid["reference.frequency"].
std::string axis_field(const char* section, const std::string& path) { return std::string(section) + "[\"" + path + "\"]"; }

}  // namespace

const json* find_path(const json& doc, const std::string& path) {
  const json* cur = &doc;
  for (const auto& s : split_path(path, path)) {
    if (!cur->is_object()) return nullptr;
    auto it = cur->find(s.key);
    if (it == cur->end()) return nullptr;
    cur = &*it;
    if (s.index >= 0) {
      if (!cur->is_array() || static_cast<std::size_t>(s.index) >= cur->size()) return nullptr;
      cur = &(*cur)[static_cast<std::size_t>(s.index)];
    }
  }
  return cur;
}

void set_path(json& doc, const std::string& path, const json& value, const std::string& field) {
  json* cur = &doc;
  std::string walked;
  for (const auto& s : split_path(path, field)) {
    if (cur->is_null()) *cur = json::object();
    if (!cur->is_object())
      throw ConfigError(field, "cannot follow '" + path + "': " + (walked.empty() ? "the base" : "'" + walked + "'") +
                                   " is not an object in the base experiment");
    walked += (walked.empty() ? "" : ".") + s.key;
    cur = &(*cur)[s.key];
    if (s.index >= 0) {
      if (!cur->is_array() || static_cast<std::size_t>(s.index) >= cur->size())
        throw ConfigError(field, "cannot follow '" + path + "': the base experiment has no '" + walked + "[" +
                                     std::to_string(s.index) + "]'");
      cur = &(*cur)[static_cast<std::size_t>(s.index)];
      // Appended piecewise: GCC 12 warns (-Wrestrict, a false positive) on "[" + to_string(i) + "]".
      walked += '[';
      walked += std::to_string(s.index);
      walked += ']';
    }
  }
  *cur = value;
}

nlohmann::ordered_json parse_ordered(const std::string& text) {
  try {
    parse_body(text);  // the checks (and their messages); then again, keeping the keys' order
    return nlohmann::ordered_json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw ConfigError("", std::string("invalid JSON: ") + e.what());
  }
}

Study Study::parse_text(const std::string& text, const ParseLimits& limits, PresetLookup presets) {
  return parse(parse_ordered(text), limits, std::move(presets));
}

Study Study::parse(const nlohmann::ordered_json& ordered, const ParseLimits& limits, PresetLookup presets) {
  if (!ordered.is_object()) throw ConfigError("", "a study spec is an object {\"name\", \"base\", \"grid\" | \"vary\"}");
  const json spec(ordered);  // sorted keys, for lookups; the axes are read from `ordered`
  check_keys(spec, "", {"name", "base", "grid", "samples", "seed", "vary", "keep_traces", "rank_by"});
  Study s;
  s.spec_ = ordered;
  s.limits_ = limits;
  s.metrics_limits_ = limits;
  s.presets_ = std::move(presets);
  s.metrics_limits_.max_values = std::numeric_limits<double>::infinity();  // no trace is kept
  if (auto it = spec.find("name"); it != spec.end()) {
    if (!it->is_string() || it->get<std::string>().size() > 200) throw ConfigError("name", "expected a string of at most 200 characters");
    s.name_ = it->get<std::string>();
    require_printable(s.name_, "name");
  } else {
    s.name_ = "study";
  }
  auto base = spec.find("base");
  if (base == spec.end() || !base->is_object()) throw ConfigError("base", "expected the base experiment (an object)");
  s.base_ = *base;
  check_simulated(s.base_, "base.");
  ExperimentConfig base_cfg;
  try {
    // With controller.type as an axis, the base's preset is checked for the axis's first type
    // (the base's own type may not be one the preset covers); every point is checked below.
    json first = s.base_;
    if (auto g = spec.find("grid"); g != spec.end() && g->is_object())
      if (auto t = g->find("controller.type"); t != g->end() && t->is_array() && !t->empty() && first.contains("controller") &&
                                               first["controller"].is_object())
        first["controller"]["type"] = t->front();
    resolve_preset(first, s.presets_);
    base_cfg = parse_experiment(first, s.metrics_limits_);
  } catch (const ConfigError& e) {
    throw ConfigError("base." + e.field(), std::string(e.what()).substr(e.field().empty() ? 0 : e.field().size() + 2));
  }
  if (auto it = spec.find("keep_traces"); it != spec.end())
    s.keep_traces_ = static_cast<int>(number_in(*it, "keep_traces", 0, 50));
  if (auto it = spec.find("rank_by"); it != spec.end()) {
    static const char* kMetrics[] = {"e_rl", "e_rms", "e_max", "u_rms", "du_max"};
    bool ok = false;
    for (const char* m : kMetrics) ok = ok || (it->is_string() && it->get<std::string>() == m);
    if (!ok) throw ConfigError("rank_by", "expected one of e_rl, e_rms, e_max, u_rms, du_max");
    s.rank_by_ = it->get<std::string>();
  }

  const bool has_grid = spec.contains("grid"), has_vary = spec.contains("vary");
  if (!has_grid && !has_vary) throw ConfigError("grid", "a study needs \"grid\" (a sweep) or \"vary\" (Monte-Carlo), or both");
  if (!has_vary)
    for (const char* k : {"samples", "seed"})
      if (spec.contains(k)) throw ConfigError(k, "only for Monte-Carlo studies (with \"vary\")");
  std::size_t grid_points = 1;
  if (has_grid) {
    s.kind_ = "grid";
    const auto& g = ordered["grid"];  // in the order written
    if (!g.is_object() || g.empty()) throw ConfigError("grid", "expected an object {PATH: values} with at least one axis");
    for (auto it = g.begin(); it != g.end(); ++it) {
      const std::string field = axis_field("grid", it.key());
      split_path(it.key(), field);
      Axis a;
      a.path = it.key();
      const json v(it.value());
      if (v.is_array()) {
        if (v.empty() || v.size() > kMaxStudyPoints) throw ConfigError(field, "expected 1 to 100000 values");
        for (std::size_t i = 0; i < v.size(); ++i) {
          if (v[i].is_object() || v[i].is_array() || v[i].is_null())
            throw ConfigError(field + "[" + std::to_string(i) + "]", "expected a number, string or boolean");
          a.values.push_back(v[i]);
        }
      } else if (v.is_object() && v.size() == 1 && (v.contains("linspace") || v.contains("logspace"))) {
        const bool log = v.contains("logspace");
        const std::string f = field + (log ? ".logspace" : ".linspace");
        const json& r = v.begin().value();
        if (!r.is_array() || r.size() != 3) throw ConfigError(f, "expected [a, b, n]");
        const double lo = number_in(r[0], f + "[0]", log ? -300 : -1e300, log ? 300 : 1e300);
        const double hi = number_in(r[1], f + "[1]", log ? -300 : -1e300, log ? 300 : 1e300);
        if (!r[2].is_number_integer()) throw ConfigError(f + "[2]", "n: expected an integer in [1, 100000]");
        const double n = number_in(r[2], f + "[2]", 1, static_cast<double>(kMaxStudyPoints));
        const auto xs = log ? study::logspace(lo, hi, static_cast<std::size_t>(n)) : study::linspace(lo, hi, static_cast<std::size_t>(n));
        // Integer ends whose values all fall on integers give integers (a seed axis: [1, 100, 100]).
        bool ints = !log && r[0].is_number_integer() && r[1].is_number_integer();
        for (double x : xs) ints = ints && x == std::floor(x) && std::abs(x) < 9e15;
        for (double x : xs) ints ? a.values.emplace_back(static_cast<std::int64_t>(x)) : a.values.emplace_back(x);
      } else {
        throw ConfigError(field, "expected a list of values, {\"linspace\": [a, b, n]} or {\"logspace\": [a, b, n]}");
      }
      s.sizes_.push_back(a.values.size());
      s.axes_.push_back(std::move(a));
    }
    grid_points = study::grid_size(s.sizes_);
    s.size_ = grid_points;
    if (s.size_ > kMaxStudyPoints)
      throw ConfigError("grid", "the product of the axes has more than 100000 points; split the study");
    s.grid_axes_ = s.axes_.size();
  }
  if (has_vary) {
    // With a grid too, every grid point gets the same cloud of samples (sample index fastest), so
    // the grid's rows (e.g. controllers) are compared on the very same perturbed stages.
    s.kind_ = has_grid ? "grid_monte_carlo" : "monte_carlo";
    auto n = spec.find("samples");
    if (n == spec.end() || !n->is_number_integer()) throw ConfigError("samples", "expected an integer in [1, 100000]");
    s.samples_ = static_cast<std::size_t>(number_in(*n, "samples", 1, static_cast<double>(kMaxStudyPoints)));
    if (s.samples_ * grid_points > kMaxStudyPoints)
      throw ConfigError("samples", "grid points x samples exceeds 100000; split the study");
    s.size_ = s.samples_ * grid_points;
    if (auto sd = spec.find("seed"); sd != spec.end()) {
      if (!sd->is_number_integer() || sd->get<double>() < 0 || sd->get<double>() > 9007199254740991.0)
        throw ConfigError("seed", "expected an integer in [0, 9007199254740991]");
      s.seed_ = sd->get<std::uint64_t>();
    }
    const auto& v = ordered["vary"];  // in the order written
    if (!v.is_object() || v.empty()) throw ConfigError("vary", "expected an object {PATH: distribution} with at least one entry");
    const json canonical = to_json(base_cfg);  // every default spelled out: the values "relative" scales
    for (auto it = v.begin(); it != v.end(); ++it) {
      const std::string field = axis_field("vary", it.key());
      split_path(it.key(), field);
      Axis a;
      a.path = it.key();
      const json* bv = find_path(canonical, a.path);
      if (!bv) bv = find_path(s.base_, a.path);
      if (!bv || !bv->is_number())
        throw ConfigError(field, "'" + a.path + "' is not a numeric field of the base experiment (Monte-Carlo varies numbers)");
      a.base_value = bv->get<double>();
      a.integer = bv->is_number_integer();
      const json d(it.value());
      if (!d.is_object() || d.size() != 1)
        throw ConfigError(field, "expected one of {\"relative\": r}, {\"uniform\": [lo, hi]}, {\"normal\": [mean, std]}");
      const std::string key = d.begin().key();
      const json& p = d.begin().value();
      const std::string f = field + "." + key;
      using K = study::Distribution::Kind;
      if (key == "relative") {
        a.dist = {K::kRelative, number_in(p, f, 0.0, 1.0), 0.0};
      } else if (key == "uniform" || key == "normal") {
        if (!p.is_array() || p.size() != 2) throw ConfigError(f, key == "uniform" ? "expected [lo, hi]" : "expected [mean, std]");
        const double x0 = number_in(p[0], f + "[0]", -1e300, 1e300);
        const double x1 = number_in(p[1], f + "[1]", key == "uniform" ? x0 : 0.0, 1e300);
        a.dist = {key == "uniform" ? K::kUniform : K::kNormal, x0, x1};
      } else {
        throw ConfigError(field + "." + key, "unknown distribution (allowed: relative, uniform, normal)");
      }
      s.axes_.push_back(std::move(a));
    }
  }
  // Every point must be a valid experiment: report the first bad one before anything runs.
  for (std::size_t k = 0; k < s.size_; ++k) s.experiment(k);
  return s;
}

std::vector<std::string> Study::axes() const {
  std::vector<std::string> out;
  for (const auto& a : axes_) out.push_back(a.path);
  return out;
}

json Study::point(std::size_t k) const {
  json p = json::object();
  const std::size_t sample = samples_ ? k % samples_ : 0, g = samples_ ? k / samples_ : k;
  if (grid_axes_ > 0) {
    const auto idx = study::grid_index(g, sizes_);
    for (std::size_t i = 0; i < grid_axes_; ++i) p[axes_[i].path] = axes_[i].values[idx[i]];
  }
  if (samples_) {
    for (std::size_t i = grid_axes_; i < axes_.size(); ++i) {
      const Axis& a = axes_[i];
      const double x = study::draw(a.dist, a.base_value, seed_, sample, i - grid_axes_);
      if (a.integer)
        p[a.path] = static_cast<std::int64_t>(std::llround(std::max(0.0, x)));
      else
        p[a.path] = x;
    }
  }
  return p;
}

json Study::config(std::size_t k) const {
  json c = base_;
  const json p = point(k);
  for (std::size_t i = 0; i < axes_.size(); ++i)
    set_path(c, axes_[i].path, p[axes_[i].path], axis_field(i < grid_axes_ ? "grid" : "vary", axes_[i].path));
  return c;
}

std::string Study::preset() const {
  const auto c = base_.find("controller");
  if (c == base_.end() || !c->is_object()) return "";
  const auto p = c->find("preset");
  return p != c->end() && p->is_string() ? p->get<std::string>() : "";
}

ExperimentConfig Study::experiment(std::size_t k) const { return experiment_with(k, metrics_limits_); }

ExperimentConfig Study::traced_experiment(std::size_t k) const { return experiment_with(k, limits_); }

ExperimentConfig Study::experiment_with(std::size_t k, const ParseLimits& limits) const {
  try {
    json c = config(k);
    check_simulated(c, "");
    resolve_preset(c, presets_);
    return parse_experiment(c, limits);
  } catch (const ConfigError& e) {
    const std::string msg = std::string(e.what()).substr(e.field().empty() ? 0 : e.field().size() + 2);
    throw ConfigError(e.field(), "point " + std::to_string(k) + " " + show_point(point(k)) + ": " + msg);
  }
}

}  // namespace pealab::json

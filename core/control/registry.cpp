// The controller registry: built-ins add themselves from their own source files
// (ControllerRegistrar), plugins at start-up and on a reload; nothing here lists controllers.
#include <algorithm>
#include <cctype>
#include <cmath>
#include <deque>
#include <memory>
#include <mutex>
#include <set>
#include <sstream>
#include <stdexcept>

#include "common/number_text.hpp"
#include "control/controller.hpp"

namespace pealab {

namespace {
// Function-local statics: registrars in other translation units may run before this one's
// namespace-scope objects would be constructed.
//
// Entries are stored once and never moved or freed (a deque only appended to keeps its
// elements in place): runs, plugin adapters and callers of find_controller() hold pointers to
// them. Readers see an immutable, ordered snapshot, replaced whole by each registration.
struct Store {
  std::mutex mutex;
  std::deque<ControllerDescriptor> entries;
  std::shared_ptr<const ControllerList::Entries> ordered = std::make_shared<const ControllerList::Entries>();
};
Store& store() {
  static Store s;
  return s;
}
std::shared_ptr<const ControllerList::Entries> snapshot() {
  Store& s = store();
  std::lock_guard lock(s.mutex);
  return s.ordered;
}
std::vector<std::string>& errors() {
  static std::vector<std::string> e;
  return e;
}

bool is_identifier(std::string_view s) {
  if (s.empty() || s.size() > 64) return false;
  if (!(std::islower(static_cast<unsigned char>(s[0])) || s[0] == '_')) return false;
  for (char ch : s)
    if (!(std::islower(static_cast<unsigned char>(ch)) || std::isdigit(static_cast<unsigned char>(ch)) || ch == '_'))
      return false;
  return true;
}

}  // namespace

ControllerList controller_registry() { return ControllerList(snapshot()); }

const ControllerDescriptor* find_controller(std::string_view type) noexcept {
  try {
    for (const auto* d : *snapshot())
      if (d->type == type) return d;
  } catch (...) {  // the snapshot is copied under a mutex: std::system_error in theory only
  }
  return nullptr;
}

std::vector<double> default_params(const ControllerText& info) {
  std::vector<double> v;
  v.reserve(info.schema.size());
  for (const auto& s : info.schema) v.push_back(s.default_value);
  return v;
}

std::optional<std::string> check_descriptor(const ControllerText& d) {
  const std::string t(d.type);
  if (!is_identifier(d.type))
    return "type '" + t + "' must be 1 to 64 characters of a-z, 0-9 and '_', starting with a letter";
  if (d.label.empty()) return t + ": empty label";
  if (d.description.empty()) return t + ": empty description";
  std::set<std::string_view> names;
  for (const auto& s : d.schema) {
    const std::string where = t + ".params." + std::string(s.name);
    if (!is_identifier(s.name)) return t + ": parameter name '" + std::string(s.name) + "' is not an identifier";
    if (!names.insert(s.name).second) return where + ": duplicate parameter";
    if (!std::isfinite(s.min) || !std::isfinite(s.max) || s.min > s.max)
      return where + ": range [" + num(s.min) + ", " + num(s.max) + "] is not a finite interval";
    if (!param_in_range(s, s.default_value))
      return where + ": default " + num(s.default_value) + " is outside " + describe_range(s);
    if (s.help.empty()) return where + ": empty help";
  }
  std::set<std::string_view> channels;
  for (const auto& c : fixed_channels()) channels.insert(c.name);
  for (const auto& s : d.signals) {
    if (!is_identifier(s.name)) return t + ": signal name '" + std::string(s.name) + "' is not an identifier";
    if (!channels.insert(s.name).second)
      return t + ": signal '" + std::string(s.name) + "' repeats a trace channel name";
    bool known = s.group.empty();
    for (const auto& g : chart_groups()) known = known || g.key == s.group;
    if (!known) return t + ": signal '" + std::string(s.name) + "' names an unknown chart group '" + std::string(s.group) + "'";
  }
  for (const auto& dim : d.tuning) {
    const auto i = find_param(d.schema, dim.name);
    if (!i) return t + ": tuning dimension '" + std::string(dim.name) + "' names no parameter";
    const auto& s = d.schema[*i];
    if (!(dim.lo < dim.hi) || dim.lo < s.min || dim.hi > s.max || (dim.log && dim.lo <= 0.0))
      return t + ": tuning range of '" + std::string(dim.name) + "' must lie inside " + describe_range(s) +
             " with lo < hi (and lo > 0 when log)";
  }
  for (const auto& p : d.presets) {
    if (!is_identifier(p.name) || p.name == "paper")
      return t + ": preset name '" + std::string(p.name) + "' must be an identifier other than 'paper'";
    auto v = default_params(d);
    for (const auto& pv : p.values) {
      const auto i = find_param(d.schema, pv.name);
      if (!i) return t + ": preset '" + std::string(p.name) + "' names no parameter '" + std::string(pv.name) + "'";
      v[*i] = pv.value;
    }
    if (auto e = check_controller_params(d, v))
      return t + ": preset '" + std::string(p.name) + "': " + e->field + ": " + e->message;
  }
  if (auto e = check_controller_params(d, default_params(d)))
    return t + ": the defaults fail their own check: " + e->field + ": " + e->message;
  return std::nullopt;
}

const ControllerDescriptor& register_controller(ControllerDescriptor d) {
  if (auto problem = check_descriptor(d)) throw std::invalid_argument(*problem);
  if (!d.create) throw std::invalid_argument(std::string(d.type) + ": no factory");
  Store& s = store();
  std::lock_guard lock(s.mutex);
  for (const auto* old : *s.ordered)
    if (old->type == d.type)
      throw std::invalid_argument("duplicate controller type '" + std::string(d.type) + "'" +
                                  (old->plugin_file.empty() ? " (a built-in)" : " (already loaded from " + old->plugin_file + ")"));
  const ControllerDescriptor& added = s.entries.emplace_back(std::move(d));
  auto next = std::make_shared<ControllerList::Entries>(*s.ordered);
  auto at = std::upper_bound(next->begin(), next->end(), added.order,
                             [](int o, const ControllerDescriptor* x) { return o < x->order; });
  next->insert(at, &added);
  s.ordered = std::move(next);
  return added;
}

const std::vector<std::string>& registration_errors() noexcept { return errors(); }

ControllerRegistrar::ControllerRegistrar(ControllerDescriptor d) noexcept {
  try {
    register_controller(std::move(d));
  } catch (const std::exception& ex) {
    try {
      errors().emplace_back(ex.what());
    } catch (...) {
    }
  }
}

std::optional<ParamError> check_controller_params(const ControllerText& d, std::span<const double> values) {
  if (auto e = check_ranges(d.schema, values)) return e;
  if (d.validate) return d.validate(values);
  return std::nullopt;
}

std::unique_ptr<Controller> create_controller(const ControllerDescriptor& d, std::span<const double> values) {
  const std::vector<double> defaults = values.empty() ? default_params(d) : std::vector<double>{};
  const std::span<const double> v = values.empty() ? std::span<const double>(defaults) : values;
  if (auto e = check_controller_params(d, v))
    throw std::invalid_argument("controller.params" + (e->field.empty() ? "" : "." + e->field) + ": " + e->message);
  return d.create(v);
}

std::optional<ParamError> check_u_range(std::span<const double> v, std::size_t u_min, std::size_t u_max) {
  if (v[u_max] > v[u_min]) return std::nullopt;
  return ParamError{"u_max", "must be greater than u_min (" + num(v[u_min]) + ")"};
}

namespace {
constexpr std::array<SignalSpec, 7> kFixed{{
    {"t", "s", "", "time of the sample (t < 0: settling)"},
    {"xd", "um", "pos", "reference position"},
    {"x", "um", "pos", "measured position (after the ADC)"},
    {"x_true", "um", "", "true position of the simulated stage"},
    {"u", "V", "u", "applied input (after the DAC)"},
    {"e", "um", "err", "tracking error e = x - xd (eq. 50)"},
    {"d", "um", "", "input disturbance (equivalent static displacement)"},
}};
constexpr std::array<ChartGroup, 4> kGroups{{
    {"pos", "Position", "xd reference, x measured", "µm"},
    {"err", "Tracking error e", "e = x − xd", "µm"},
    {"u", "Control input", "u and its parts", "V"},
    {"adapt", "Adaptation", "adaptive gains and estimates", ""},
}};
}  // namespace

std::span<const SignalSpec> fixed_channels() noexcept { return kFixed; }
std::span<const ChartGroup> chart_groups() noexcept { return kGroups; }

}  // namespace pealab

// The stage backend registry (stage_backend.hpp): backends add themselves from their own
// folders (StageBackendRegistrar); nothing here lists them.
#include "stages/stage_backend.hpp"

#include <algorithm>
#include <cmath>
#include <set>
#include <stdexcept>

#include "json/experiment_json.hpp"
#include "stages/stage_fields.hpp"

namespace pealab::stages {

namespace backends {
void register_builtin();  // generated from the enabled backends (backends.cmake)
}

using nlohmann::json;
using pealab::json::ConfigError;

namespace {

// Function-local statics: registrars in other translation units may run before this one's
// namespace-scope objects would be constructed.
std::vector<StageBackend>& entries() {
  static std::vector<StageBackend> e;
  return e;
}
std::vector<std::string>& errors() {
  static std::vector<std::string> e;
  return e;
}

const char* kind_name(SettingField::Kind k) {
  switch (k) {
    case SettingField::Kind::kString: return "string";
    case SettingField::Kind::kInteger: return "integer";
    case SettingField::Kind::kNumber: return "number";
  }
  return "string";
}

std::string check_backend(const StageBackend& b) {
  const std::string n(b.name);
  if (n.empty() || n.size() > 16 ||
      !std::all_of(n.begin(), n.end(), [](char c) { return (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '_'; }))
    return "stage backend name '" + n + "' must be 1 to 16 characters of a-z, 0-9 and '_'";
  if (b.label.empty() || b.description.empty()) return n + ": empty label or description";
  if (!b.parse || !b.to_json || !b.make_io) return n + ": parse, to_json and make_io are all required";
  std::set<std::string_view> names;
  for (const auto& f : b.fields) {
    const std::string where = n + "." + std::string(f.name);
    if (f.name.empty() || !names.insert(f.name).second) return where + ": empty or duplicate setting name";
    if (f.help.empty()) return where + ": empty help";
    if (f.kind != SettingField::Kind::kString || f.max > 0) {
      if (!(f.min <= f.max) || !std::isfinite(f.min) || !std::isfinite(f.max)) return where + ": range is not a finite interval";
    }
    const bool has_default = f.presence == SettingField::Presence::kDefault;
    if (has_default && f.kind != SettingField::Kind::kString && (f.default_number < f.min || f.default_number > f.max))
      return where + ": default outside its range";
    if (has_default && !f.choices.empty() &&
        std::find(f.choices.begin(), f.choices.end(), f.default_text) == f.choices.end())
      return where + ": default is not one of its choices";
  }
  return "";
}

void add(StageBackend backend) {
  if (auto problem = check_backend(backend); !problem.empty()) throw std::invalid_argument(problem);
  auto& e = entries();
  for (const auto& b : e)
    if (b.name == backend.name) throw std::invalid_argument("duplicate stage backend '" + std::string(backend.name) + "'");
  auto at = std::lower_bound(e.begin(), e.end(), backend.name,
                             [](const StageBackend& x, std::string_view n) { return x.name < n; });
  e.insert(at, std::move(backend));
}

bool g_in_builtin = false;  // register_builtin() is running: its calls go straight to add()

// The built-in backends register on first use (a registrar of a static object may run before or
// after this: both end up in the same sorted list). One failing backend does not hide the others.
void ensure_builtin() noexcept {
  static const bool done = [] {
    g_in_builtin = true;
    try {
      backends::register_builtin();
    } catch (const std::exception& ex) {
      try {
        errors().emplace_back(ex.what());
      } catch (...) {
      }
    }
    g_in_builtin = false;
    return true;
  }();
  (void)done;
}

}  // namespace

const std::vector<StageBackend>& stage_backends() noexcept {
  ensure_builtin();
  return entries();
}

const StageBackend* find_stage_backend(std::string_view name) noexcept {
  for (const auto& b : stage_backends())
    if (b.name == name) return &b;
  return nullptr;
}

void register_stage_backend(StageBackend backend) {
  if (!g_in_builtin) ensure_builtin();
  add(std::move(backend));
}

const std::vector<std::string>& stage_backend_errors() noexcept { return errors(); }

StageBackendRegistrar::StageBackendRegistrar(StageBackend backend) noexcept {
  try {
    register_stage_backend(std::move(backend));
  } catch (const std::exception& ex) {
    try {
      errors().emplace_back(ex.what());
    } catch (...) {
    }
  }
}

std::shared_ptr<const BackendSettings> parse_backend_settings(const StageBackend& backend, const json& entry,
                                                              const std::string& path,
                                                              std::span<const std::string_view> common) {
  std::vector<std::string_view> allowed(common.begin(), common.end());
  for (const auto& f : backend.fields) allowed.push_back(f.name);
  fields::check_keys(entry, path, allowed, " for backend \"" + std::string(backend.name) + "\"");
  json checked = json::object();
  for (const auto& f : backend.fields) {
    const std::string key(f.name);
    const bool required = f.presence == SettingField::Presence::kRequired;
    if (f.presence == SettingField::Presence::kOptional && fields::member(entry, f.name).is_null()) {
      checked[key] = nullptr;
      continue;
    }
    switch (f.kind) {
      case SettingField::Kind::kNumber:
        checked[key] = fields::number(entry, path, f.name, f.default_number, f.min, f.max, f.unit, required);
        break;
      case SettingField::Kind::kInteger:
        checked[key] = fields::integer(entry, path, f.name, static_cast<std::int64_t>(f.default_number),
                                       static_cast<std::int64_t>(f.min), static_cast<std::int64_t>(f.max), required);
        break;
      case SettingField::Kind::kString: {
        const auto max_len = f.max > 0 ? static_cast<std::size_t>(f.max) : std::size_t{300};
        std::string s = fields::text(entry, path, f.name, std::string(f.default_text), max_len, required);
        if (!f.choices.empty() && std::find(f.choices.begin(), f.choices.end(), s) == f.choices.end()) {
          std::string list;
          for (std::size_t i = 0; i < f.choices.size(); ++i)
            list += (i == 0 ? "" : i + 1 == f.choices.size() ? " or " : ", ") + std::string(f.choices[i]);
          throw ConfigError(fields::join_path(path, f.name), "expected " + list + ", got \"" + s + "\"");
        }
        checked[key] = std::move(s);
        break;
      }
    }
  }
  return backend.parse(checked, path);
}

json stage_backends_json() {
  json out = json::array();
  for (const auto& b : stage_backends()) {
    json settings = json::array();
    for (const auto& f : b.fields) {
      const bool has_default = f.presence == SettingField::Presence::kDefault;
      json s = {{"name", f.name},
                {"type", kind_name(f.kind)},
                {"required", f.presence == SettingField::Presence::kRequired},
                {"help", f.help}};
      if (!f.unit.empty()) s["unit"] = f.unit;
      if (f.kind == SettingField::Kind::kString) {
        if (f.max > 0) s["max_length"] = static_cast<std::int64_t>(f.max);
        if (!f.choices.empty()) s["enum"] = std::vector<std::string>(f.choices.begin(), f.choices.end());
        if (has_default) s["default"] = f.default_text;
      } else {
        s["minimum"] = f.min;
        s["maximum"] = f.max;
        if (has_default) {
          if (f.kind == SettingField::Kind::kInteger) s["default"] = static_cast<std::int64_t>(f.default_number);
          else s["default"] = f.default_number;
        }
      }
      settings.push_back(std::move(s));
    }
    out.push_back({{"name", b.name}, {"label", b.label}, {"description", b.description}, {"settings", settings}});
  }
  return out;
}

}  // namespace pealab::stages

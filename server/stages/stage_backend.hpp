#pragma once
// Stage backends as descriptors, the way controllers are: each backend (server/stages/backends/
// <name>/) declares its name, the settings a stages-file entry gives it (a field table), how to
// turn checked settings into its typed settings and back into JSON, and how to build its StageIo.
// It registers itself from its own source file (StageBackendRegistrar); nothing else names it.
// The stages-file parser, GET /api/stages, the API document and the runs all read this registry.
#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "stages/stage_config.hpp"
#include "stages/stage_io.hpp"

namespace pealab::stages {

/// One setting of a backend as the stages file spells it: the one table the parser checks
/// against and the API document is generated from.
struct SettingField {
  enum class Kind { kString, kInteger, kNumber };
  /// kRequired: the entry must give it; kDefault: absent = the default; kOptional: absent = null
  /// (the backend decides what that means, e.g. "no reply timeout").
  enum class Presence { kRequired, kDefault, kOptional };
  std::string_view name;
  Kind kind = Kind::kString;
  Presence presence = Presence::kDefault;
  std::string_view unit;                   ///< "s", "V", "" ...
  double min = 0.0, max = 0.0;             ///< number/integer range; string: max length in `max`
  double default_number = 0.0;             ///< number/integer default (kDefault)
  std::string_view default_text;           ///< string default (kDefault)
  std::span<const std::string_view> choices;  ///< string: the allowed values (empty = any)
  std::string_view help;
};

/// A backend's typed settings (each backend derives its own; read back by its own functions).
class BackendSettings {
 public:
  virtual ~BackendSettings() = default;
};

/// A stage backend: {name, parse settings, to_json, make StageIo}.
struct StageBackend {
  std::string_view name;          ///< the stages file's `backend`, e.g. "udp"
  std::string_view label;         ///< e.g. "UDP hardware-in-the-loop link"
  std::string_view description;   ///< one sentence for the API document and errors
  std::span<const SettingField> fields;
  /// Typed settings from the entry's fields, already checked against `fields` (every field
  /// present: defaults filled in, kOptional ones absent from the entry are null). Throws json::ConfigError naming `path.field` for what a
  /// field table cannot say (an address's syntax, an absolute path).
  std::shared_ptr<const BackendSettings> (*parse)(const nlohmann::json& fields, const std::string& path) = nullptr;
  /// The settings as GET /api/stages shows them (the stages file's names).
  nlohmann::json (*to_json)(const BackendSettings& settings) = nullptr;
  /// The StageIo of one stage, not opened yet. May throw std::invalid_argument.
  std::unique_ptr<StageIo> (*make_io)(const BackendSettings& settings, const Calibration& calibration) = nullptr;
};

/// Every registered backend, in name order.
const std::vector<StageBackend>& stage_backends() noexcept;
/// A backend by name, or nullptr.
const StageBackend* find_stage_backend(std::string_view name) noexcept;
/// Registers a backend; throws std::invalid_argument for a duplicate name, a missing function or
/// a field table that contradicts itself.
void register_stage_backend(StageBackend backend);
/// Problems of registrars that ran before main (tests check it is empty).
const std::vector<std::string>& stage_backend_errors() noexcept;

/// Registers a backend from a namespace-scope object in the backend's own file.
struct StageBackendRegistrar {
  explicit StageBackendRegistrar(StageBackend backend) noexcept;
};

/// Reads a stage entry's settings of `backend`: every key of `entry` but `common` must be one of
/// the backend's fields (unknown ones are refused naming the allowed list), each field checked
/// against its kind and range, defaults filled in; then `backend.parse`.
std::shared_ptr<const BackendSettings> parse_backend_settings(const StageBackend& backend, const nlohmann::json& entry,
                                                              const std::string& path,
                                                              std::span<const std::string_view> common);

/// The field table as JSON (for the API document and GET /api/stages `backends`):
/// [{name, label, description, settings: [{name, type, required, unit, minimum, maximum,
///   max_length, default, enum, help}]}] in name order (absent keys: not applicable).
nlohmann::json stage_backends_json();

}  // namespace pealab::stages

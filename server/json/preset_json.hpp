#pragma once
// `controller.preset` in an experiment document: the named gain preset's params become the base
// and the document's own `params` override them; the name is what the run keeps as provenance.
// Resolved before parse_experiment (which knows no preset), by whoever knows the presets: the
// server (saved presets, then the built-in ones), the CLI and cluster shards (built-in only).
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

namespace pealab::json {

/// The params object of a gain preset for a controller type, or nullopt when there is none. May
/// throw ConfigError (e.g. a saved preset that holds another type's gains).
using PresetLookup = std::function<std::optional<nlohmann::json>(const std::string& name, const std::string& type)>;

/// {"controller": {"type", "preset": NAME, "params"}} -> {"controller": {"type", "params": the
/// preset's params, then the explicit ones}}; returns NAME ("" when the document names no
/// preset). Throws ConfigError naming `controller.preset` (not a name, no such preset for that
/// type, or no `lookup`).
std::string resolve_preset(nlohmann::json& experiment, const PresetLookup& lookup);

}  // namespace pealab::json

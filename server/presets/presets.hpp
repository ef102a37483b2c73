#pragma once
// Controller presets: "paper" = the schema defaults (Table 1), "tuned" = the committed output of
// `pealab tune` (server/presets/tuned/<type>.json), embedded into the binary at build time.
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "experiment/paper_suite.hpp"

namespace pealab::presets {

/// The committed tuned preset document of a type, exactly as `pealab tune` printed it
/// ({"type", "gains": "tuned", "params": {...}, "tuning": {...}}), or nullptr.
const nlohmann::json* tuned_document(std::string_view type);
/// Tuned params object {"name": value, ...} of a type, or nullopt.
std::optional<nlohmann::json> tuned(std::string_view type);
/// Tuned params in schema order (validated against the schema), or nullopt.
std::optional<std::vector<double>> tuned_params(std::string_view type);
/// Table 1 params object of a type (schema defaults); empty object for an unknown type.
nlohmann::json paper(std::string_view type);
/// {"paper": {...}, "tuned": {...}} for GET /api/controllers (no "tuned" key without a preset).
nlohmann::json presets_json(std::string_view type);
/// Lookup for paper_suite_jobs().
TunedParamsLookup tuned_lookup();

}  // namespace pealab::presets

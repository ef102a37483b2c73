#pragma once
// `controller.preset` resolved among the built-in gain sets only (those GET /api/controllers
// lists per type: paper, a controller's declared sets, the committed tuned ones): where no
// database is at hand (pealab run, study, study plan and cluster shards).
#include "json/preset_json.hpp"

namespace pealab::presets {

json::PresetLookup builtin_lookup();

}  // namespace pealab::presets

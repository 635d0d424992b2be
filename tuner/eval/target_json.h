// A target as the JSON a configuration reads back (its type and its stored
// fields by core/target_fields.h's tables): written into staircase.json and
// the reports, and hashed into the journal's problem fingerprint.
#pragma once

#include <nlohmann/json.hpp>

#include "core/target.h"

namespace ddtune {

/// A target as configuration JSON (docs/MODEL.md section 7); a zigzag as the polyline it made.
nlohmann::json target_to_json(const Target& target);

}  // namespace ddtune

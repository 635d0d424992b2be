// Shared test fixtures: configurations built from the bundled paper profile.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "experiments/config/config.h"

namespace ddtune::test {

/// The paper profile with `patch` merged over it (a "base": "paper" document),
/// with the idealised controller (`"deployment": "ideal"`) unless the patch
/// gives a deployment or a controller mode: most core tests check the model
/// itself (docs/MODEL.md sections 3-9); the deployed controller (section 6a)
/// has its own tests.
inline Config paper_config(nlohmann::json patch) {
  nlohmann::json doc = {{"base", "paper"},
                        {"simulation", {{"dt", 0.001}, {"duration", 5.0}}},
                        {"target", {{"type", "stationary"}, {"position", {5.0, 5.0}}}}};
  const bool says = patch.is_object() && (patch.contains("deployment") ||
                                          (patch.contains("controller") && patch["controller"].is_object() &&
                                           (patch["controller"].contains("mode") || patch["controller"].contains("period"))));
  if (!says) doc["deployment"] = "ideal";
  if (patch.is_object()) doc.merge_patch(patch);
  return parse_config(resolve_base(doc, "."));
}

/// A file of the source tree (tests run from any directory).
inline std::string source_path(const std::string& relative) { return std::string(DDTUNE_SOURCE_DIR) + "/" + relative; }

/// `j` without every object key whose name contains "wall" (measured times).
inline nlohmann::json without_wall_times(const nlohmann::json& j) {
  if (j.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (auto it = j.begin(); it != j.end(); ++it)
      if (it.key().find("wall") == std::string::npos) out[it.key()] = without_wall_times(it.value());
    return out;
  }
  if (j.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const nlohmann::json& v : j) out.push_back(without_wall_times(v));
    return out;
  }
  return j;
}

/// The paper robot tuned on one 8 s line (the kill, resume and interrupt tests).
inline constexpr const char* kLineTuningConfig = R"({"base": "paper", "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 8, "dt": 0.0025},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}}]}})";

/// The index of the gain named `name` in Gains (Gains::kNames), -1 if none.
inline int gain_index(const char* name) {
  for (int i = 0; i < Gains::kSize; ++i)
    if (std::string(name) == Gains::kNames[static_cast<std::size_t>(i)]) return i;
  return -1;
}

}  // namespace ddtune::test

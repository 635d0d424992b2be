// The `tuning` section of a configuration (docs/TUNING.md): scenarios with
// weighted cost terms, constraints, the search space and the tuner options.
// Strict, like the rest of the configuration: errors name their JSON pointer.
#pragma once

#include <string>
#include <vector>

#include "cost/problem.h"
#include "experiments/config.h"
#include "tuner/search_space.h"
#include "tuner/tuner.h"

namespace ddtune {

struct TuningSetup {
  TuningProblem problem;
  SearchSpace space;
  TunerOptions options;
  std::vector<std::string> methods;  ///< what `compare` runs (besides paper and staircase)
  bool from_default = false;         ///< the bundled default problem was used
};

/// Loads a configuration for tune, staircase and compare: like load_config,
/// but what the file leaves out (controller, simulation, target, tuning) comes
/// from the bundled experiments/tuning/default.json, so robot and motor suffice.
Config load_tuning_config(const std::filesystem::path& path);
/// The same for a document already read (relative bases resolve against `dir`).
Config tuning_config_from(nlohmann::json user, const std::filesystem::path& dir);

/// The config's tuning section, or the bundled default (experiments/tuning/default.json)
/// applied to the config's robot, motor and controller when it has none.
TuningSetup parse_tuning(const Config& cfg);

}  // namespace ddtune

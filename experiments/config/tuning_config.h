// The `tuning` section of a configuration (docs/TUNING.md): scenarios with
// weighted cost terms, constraints, the search space and the tuner options.
// Strict, like the rest of the configuration: errors name their JSON pointer.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "cost/requirements.h"
#include "experiments/config/config.h"
#include "tuner/eval/search_space.h"
#include "tuner/search/tuner.h"

namespace ddtune {

struct TuningSetup {
  TuningProblem problem;  ///< its constraints include those of the requirements
  SearchSpace space;
  TunerOptions options;
  std::vector<std::string> methods;  ///< what `compare` runs (besides the start gains and staircase)
  bool from_default = false;         ///< the robot-relative default scenarios were used
  bool budget_given = false;         ///< tuning.budget was set (else the method's default)
  std::vector<Requirement> requirements;
  double requirement_margin = 0.15;  ///< search constraints at (1 - margin) limit
  RobotLimits limits;                ///< of the config's robot
  std::vector<std::string> warnings; ///< scenarios asking more than the robot can do, ...
};

/// Loads a configuration for tune, staircase and compare: like load_config,
/// but what the file leaves out (controller, simulation, target, tuning) comes
/// from the bundled experiments/tuning/default.json, so robot and motor suffice.
Config load_tuning_config(const std::filesystem::path& path);

/// A configuration for one run (`simulate`, `bench --config`): the file, with
/// each of `controller`, `simulation` and `target` that it does not give taken
/// whole from the tuning defaults (experiments/tuning/default.json), so a
/// robot-and-motor file runs the start gains on tune's fixed target. A section
/// the file gives is used as written (no key of the defaults is merged in).
Config load_run_config(const std::filesystem::path& path);
/// The same for a document already read (relative bases resolve against `dir`).
Config tuning_config_from(nlohmann::json user, const std::filesystem::path& dir);

/// The config's tuning section, or the bundled default (experiments/tuning/default.json)
/// applied to the config's robot, motor and controller when it has none.
TuningSetup parse_tuning(const Config& cfg);

/// Command-line overrides of the tuning section (tune, compare, staircase).
struct TuneOverrides {
  std::optional<std::string> method;
  std::optional<long> budget, seed;
  bool resume = false;  ///< --resume: continue the journal in --out (experiments/io/journal_run.h)
  DeploymentOverride deployment;  ///< --ideal, --rate
};

/// Applies the overrides (errors name the option: exit 2), then the method's
/// default budget when neither the file nor the command line gave one, and
/// checks the budget against the minimum of each of `methods` (default: the
/// tuning method; compare passes its list, the staircase an empty one).
void apply_overrides(TuningSetup& setup, const TuneOverrides& o, const std::vector<std::string>* methods = nullptr);

/// One line per scenario that asks more than the robot can do (a target faster
/// than 0.9 v_max, a circle above the steady-circle limit, a stationary target
/// whose run is shorter than its settling limit), with the numbers.
std::vector<std::string> feasibility_warnings(const TuningProblem& p, const RobotLimits& lim);

}  // namespace ddtune

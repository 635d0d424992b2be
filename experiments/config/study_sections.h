// The `sensitivity` and `pareto` sections of a configuration, parsed with
// their key tables (experiments/config/section_keys.h). Errors are
// ConfigErrors at the JSON pointer of the key.
#pragma once

#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"
#include "tuner/analysis/sensitivity.h"
#include "tuner/search/pareto.h"

namespace ddtune {

/// Parses cfg.sensitivity (null: all defaults). The problem is for scenario names.
SensitivityOptions parse_sensitivity(const Config& cfg, const TuningProblem& problem);

/// Parses cfg.pareto (docs/PARETO.md; null: all defaults); the seed defaults to the tuning seed.
ParetoOptions parse_pareto(const Config& cfg, const TuningSetup& setup);

}  // namespace ddtune

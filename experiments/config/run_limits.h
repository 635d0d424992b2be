// Limits that keep every run finishable and its output writable
// (docs/CONFIG.md, "Limits on input"). The limits of the simulation itself
// (steps per run, RK4 sub-steps, the sampling period) are checked by
// validate() in core/params.cc and core/scenario.cc; these are the ones of what experiments/ does
// with a run.
#pragma once

#include <string>

#include "core/scenario.h"

namespace ddtune {

/// Most rows of a trajectory.csv (it is built in memory, about 400 bytes a row).
inline constexpr long kMaxTrajectoryRows = 1000000;
/// Most steps round(duration / dt) of a scenario that is run once per cost evaluation.
inline constexpr long kMaxTuningSteps = 10000000;

/// Rows of the trajectory of a run: k = 0, n, 2n, ... up to the last step.
long trajectory_rows(const SimOptions& s);

/// Throws ConfigError at /simulation/output_every if the trajectory would exceed kMaxTrajectoryRows.
void check_trajectory_rows(const SimOptions& s);

/// Throws ConfigError at `pointer` + "/simulation/duration" if a scenario that
/// tuning runs repeatedly has more than kMaxTuningSteps steps.
void check_tuning_steps(const SimOptions& s, const std::string& pointer);

/// Throws ConfigError at /simulation/duration if `bench --config`'s scenario,
/// which bench runs over and over, has more than kMaxTuningSteps steps (the
/// limit of a scenario run once per cost evaluation).
void check_bench_steps(const SimOptions& s);

/// Throws ConfigError at /simulation/dt if the staircase's step scenarios (up
/// to kStaircaseLongestStep s at the config's dt) would exceed kMaxTuningSteps.
void check_staircase_steps(const SimOptions& s);

}  // namespace ddtune

#include "experiments/config/run_limits.h"

#include "experiments/config/config.h"
#include "experiments/config/safe_text.h"
#include "tuner/search/staircase.h"

namespace ddtune {

long trajectory_rows(const SimOptions& s) { return s.steps() / s.output_every + 1; }

void check_trajectory_rows(const SimOptions& s) {
  const long rows = trajectory_rows(s);
  if (rows > kMaxTrajectoryRows)
    throw ConfigError("/simulation/output_every",
                      "the trajectory would have " + std::to_string(rows) + " rows, more than the limit of " +
                          std::to_string(kMaxTrajectoryRows) + " (raise output_every or shorten the duration)");
}

void check_tuning_steps(const SimOptions& s, const std::string& pointer) {
  if (s.steps() > kMaxTuningSteps)
    throw ConfigError(pointer + "/simulation/duration",
                      "round(duration / dt) must be at most 1e7 steps in a scenario that tuning runs once per cost "
                      "evaluation (this one has " + std::to_string(s.steps()) + ")");
}

void check_bench_steps(const SimOptions& s) {
  if (s.steps() > kMaxTuningSteps)
    throw ConfigError("/simulation/duration",
                      "round(duration / dt) must be at most 1e7 steps in a scenario that bench runs over and over "
                      "(this one has " + std::to_string(s.steps()) + ")");
}

void check_staircase_steps(const SimOptions& s) {
  SimOptions longest = s;
  longest.duration = kStaircaseLongestStep;
  if (longest.steps() > kMaxTuningSteps)
    throw ConfigError("/simulation/dt",
                      "the staircase's steps run up to " + format_double(kStaircaseLongestStep) + " s at this dt, " +
                          std::to_string(longest.steps()) + " steps, more than the limit of 1e7 (raise dt)");
}

}  // namespace ddtune

// One configured run to its output files (`ddtune simulate`, and each
// experiment of `ddtune reproduce`).
#pragma once

#include <filesystem>
#include <string>

#include "core/metrics.h"
#include "experiments/config/config.h"

namespace ddtune {

struct SimulationOutput {
  Metrics metrics;
  std::string trajectory_csv;
};

/// Runs the configured scenario with its gains, recording the trajectory.
SimulationOutput run_simulation(const Config& cfg);

/// Writes DIR/trajectory.csv and DIR/metrics.json (DIR is created), atomically.
void write_simulation(const std::filesystem::path& dir, const SimulationOutput& out, const Config& cfg);

}  // namespace ddtune

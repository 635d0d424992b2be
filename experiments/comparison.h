// `ddtune compare` and `ddtune staircase` as library functions, so that
// `reproduce` runs exactly what the commands run.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/tuning_config.h"
#include "tuner/compare.h"
#include "tuner/staircase.h"

namespace ddtune {

/// The staircase on the config's robot, as a comparison entry's job too.
StaircaseResult staircase_for(const Config& cfg, const StaircaseOptions& o);
nlohmann::ordered_json staircase_to_json(const StaircaseResult& r, const TuningProblem* combined);

/// Runs the paper's gains, the staircase and `setup.methods` on setup.problem;
/// writes comparison.json, comparison_history.dat and (unless no_plots) the
/// figures into `out`. Returns the comparison JSON.
nlohmann::ordered_json run_comparison(const Config& cfg, const TuningSetup& setup, const std::filesystem::path& out,
                                      bool no_plots);

/// Writes staircase.json (and staircase.png unless no_plots) into `out`.
nlohmann::ordered_json write_staircase(const Config& cfg, const TuningSetup& setup, const StaircaseOptions& o,
                                       const std::filesystem::path& out, bool no_plots);

}  // namespace ddtune

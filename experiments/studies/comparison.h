// `ddtune compare` and `ddtune staircase` as library functions, so that
// `reproduce` runs exactly what the commands run.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"
#include "tuner/search/compare.h"
#include "tuner/search/staircase.h"

namespace ddtune {

/// The staircase on the config's robot, guarded by the tuning problem's
/// scenarios and requirements (unless literal), as a comparison entry's job too.
StaircaseResult staircase_for(const Config& cfg, const TuningSetup& setup, StaircaseOptions o);
/// staircase.json: the steps, the final gains and their combined cost and requirements.
nlohmann::ordered_json staircase_to_json(const StaircaseResult& r, const TuningSetup& setup, const Gains& start);

/// A tuned result's requirement check on the setup's problem, as the JSON keys
/// `requirements` and `requirements_pass` (docs/INTERFACE.md) set on `j`.
void add_requirements(nlohmann::ordered_json& j, const TuningSetup& setup, const Evaluation<double>& e);

/// Runs the config's gains (named `start_label`: "start", or "paper" for the
/// paper's), the staircase and `setup.methods` on setup.problem; writes
/// comparison.json, comparison_history.dat and (unless no_plots) the figures
/// into `out`. Returns the comparison JSON.
nlohmann::ordered_json run_comparison(const Config& cfg, const TuningSetup& setup, const std::filesystem::path& out,
                                      bool no_plots, const std::string& start_label);

/// `tune`'s responses: responses/{start,tuned}_SCENARIO.csv and (if `draw`)
/// tuning_responses.png, the start and the tuned gains on each scenario of `p`
/// (path, e_r, v, omega, voltages: experiments/report/figures.h).
void write_tune_figure(const Config& cfg, const TuningProblem& p, const Gains& start, const Gains& tuned,
                       const std::filesystem::path& out, bool draw = true);

/// Writes staircase.json (and staircase.png unless no_plots) into `out`.
nlohmann::ordered_json write_staircase(const Config& cfg, const TuningSetup& setup, const StaircaseOptions& o,
                                       const std::filesystem::path& out, bool no_plots);

}  // namespace ddtune

// tuning.json assembled, tuned_config.json, and the requirements table for
// stderr. Each result type's own JSON is beside it: tuner/eval/result_json.h
// for the core's and cost's types, tuner/search/tuner.h, tuner/analysis/margins.h.
// Keys whose names contain "wall" are measured times: the only values that
// differ between two runs of the same configuration.
#pragma once

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "cost/problem.h"
#include "cost/requirements.h"
#include "experiments/config/config.h"
#include "experiments/config/tuning_config.h"
#include "tuner/analysis/margins.h"
#include "tuner/eval/result_json.h"
#include "tuner/search/tuner.h"

namespace ddtune {

/// The configuration document with `gains` filled in (ready for `simulate`).
nlohmann::json config_with_gains(const nlohmann::json& resolved, const Gains& g);

/// The same as an aligned text table, one requirement a line, for stderr.
std::string requirements_table(const std::vector<RequirementResult>& r);
std::string requirements_table(const nlohmann::ordered_json& requirements);

/// A configuration for `simulate` from a tuning run: the config's document in
/// the usual section order (gains first, in K1..KI_tau order), `tuning` left
/// out, with the gains given; when the file had no target of its own, the
/// target and simulation of `problem`'s first scenario replace the default ones.
nlohmann::ordered_json tuned_config_json(const Config& cfg, const TuningProblem& problem, const Gains& g);

/// What tuning.json (docs/tuning.schema.json) is made of. `tune` gives every
/// part; `reproduce` leaves out the rate check, the verdict and the robust
/// report (and strips the measured times itself).
struct TuningJsonParts {
  const Config* cfg = nullptr;
  const TuningSetup* setup = nullptr;
  const TuneSummary* summary = nullptr;
  const TuningProblem* tuned_on = nullptr;  ///< the problem searched (robust or nominal); setup's when null
  double start_cost = 0;
  const std::vector<RequirementResult>* requirements = nullptr;
  const std::vector<std::string>* warnings = nullptr;
  const Margins* margins = nullptr;
  const nlohmann::ordered_json* robust = nullptr;  ///< with nominal_cost, for --robust
  double nominal_cost = 0;
  const nlohmann::ordered_json* rate_check = nullptr;
  const nlohmann::ordered_json* verdict = nullptr;
  const nlohmann::ordered_json* step_check = nullptr;  ///< the tuned gains at dt / 4 (tuner/analysis/margins.h)
  /// `tune`'s searches at a coarser step, before the one reported (empty or null: none)
  const nlohmann::ordered_json* step_refinements = nullptr;
};
/// tuning.json, the one place it is assembled: the keys in their order.
nlohmann::ordered_json tuning_json(const TuningJsonParts& parts);

}  // namespace ddtune

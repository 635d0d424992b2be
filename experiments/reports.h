// JSON renderings of tuner results (tuning.json, comparison.json). Keys whose
// names contain "wall" are measured times: the only values that differ between
// two runs of the same configuration.
#pragma once

#include <nlohmann/json.hpp>

#include "cost/problem.h"
#include "tuner/tuner.h"

namespace ddtune {

nlohmann::ordered_json gains_to_json(const Gains& g);
nlohmann::ordered_json evaluation_to_json(const Evaluation<double>& e, const TuningProblem& p);
nlohmann::ordered_json summary_to_json(const TuneSummary& s, const TuningProblem& p);
/// The problem itself (scenarios, terms, constraints), for the record.
nlohmann::ordered_json problem_to_json(const TuningProblem& p);
/// The configuration document with `gains` filled in (ready for `simulate`).
nlohmann::json config_with_gains(const nlohmann::json& resolved, const Gains& g);

}  // namespace ddtune

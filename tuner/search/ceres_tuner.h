// Least squares on the tracking residuals (cost/problem.h residuals()) with
// Ceres: Levenberg-Marquardt, bounds on the search coordinates, the Jacobian
// from Jets through the whole rollout (one Jet rollout gives every residual and
// its derivatives, so autodiff costs one pass, not one per parameter).
#pragma once

#include "tuner/search/tuner.h"

namespace ddtune {

TuneSummary run_ceres(const TuningProblem& problem, const SearchSpace& space, const TunerOptions& options);

}  // namespace ddtune

// The automatic-differentiation scalar of the tuners and the sensitivity
// analysis: a ceres::Jet carrying the derivatives with respect to all six gains.
//
// The templated evaluation (cost/problem.h) is instantiated for it once, in
// tuner/jet.cc; the `extern template` declarations below keep every other
// translation unit from instantiating the whole rollout again (build time).
#pragma once

#include <ceres/jet.h>

#include <vector>

#include "cost/problem.h"

namespace ddtune {

using Jet6 = ceres::Jet<double, 6>;

extern template Evaluation<Jet6> evaluate<Jet6>(const TuningProblem&, const GainsT<Jet6>&);
extern template void residuals<Jet6>(const TuningProblem&, const GainsT<Jet6>&, std::vector<Jet6>&, double*);
extern template MetricsT<Jet6> simulate_metrics<Jet6>(const Scenario&, const GainsT<Jet6>&);

}  // namespace ddtune

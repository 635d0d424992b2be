// The automatic-differentiation scalar of the tuners and the sensitivity
// analysis: a ceres::Jet carrying the derivatives with respect to all six gains.
//
// The templated evaluation (cost/problem.h) is instantiated for it once: the
// metrics rollout (simulate_metrics, which evaluate calls) in tuner/eval/jet.cc, the
// residuals' rollout in tuner/eval/jet_residuals.cc, two files so that a build
// compiles them side by side; the `extern template` declarations below keep
// every other translation unit from instantiating the whole rollout again
// (build time).
#pragma once

#include <ceres/jet.h>

#include <vector>

#include "cost/problem.h"

namespace ddtune {

using Jet6 = ceres::Jet<double, 6>;

extern template Evaluation<Jet6> evaluate<Jet6>(const TuningProblem&, const GainsT<Jet6>&);
extern template void residuals<Jet6>(const TuningProblem&, const GainsT<Jet6>&, std::vector<Jet6>&, double*);
extern template MetricsT<Jet6> simulate_metrics<Jet6>(const Scenario&, const GainsT<Jet6>&, RolloutStatus*);

}  // namespace ddtune

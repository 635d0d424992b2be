#include "tuner/eval/jet.h"

namespace ddtune {

// The residuals' rollout for Jets (its own observer), apart from tuner/eval/jet.cc
// so that the two compile side by side.
template void residuals<Jet6>(const TuningProblem&, const GainsT<Jet6>&, std::vector<Jet6>&, double*);

}  // namespace ddtune

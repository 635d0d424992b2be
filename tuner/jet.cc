#include "tuner/jet.h"

namespace ddtune {

template Evaluation<Jet6> evaluate<Jet6>(const TuningProblem&, const GainsT<Jet6>&);
template void residuals<Jet6>(const TuningProblem&, const GainsT<Jet6>&, std::vector<Jet6>&, double*);
template MetricsT<Jet6> simulate_metrics<Jet6>(const Scenario&, const GainsT<Jet6>&);

}  // namespace ddtune

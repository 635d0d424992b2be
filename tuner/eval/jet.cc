#include "tuner/eval/jet.h"

namespace ddtune {

// The metrics rollout for Jets, and evaluate(), which runs it per scenario.
template MetricsT<Jet6> simulate_metrics<Jet6>(const Scenario&, const GainsT<Jet6>&, RolloutStatus*);
template Evaluation<Jet6> evaluate<Jet6>(const TuningProblem&, const GainsT<Jet6>&);

}  // namespace ddtune

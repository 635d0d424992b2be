// The scalar rollouts with a type-erased observer (core/rollout.h,
// rollout_observed and rollout_sampled_observed), compiled once here so that a
// caller's lambda does not instantiate the loop again (build time). The
// batched one is in core/observed_lanes.cc.
#include "core/rollout.h"

namespace ddtune {

RolloutStatus rollout_observed(const Scenario& sc, const Gains& g, FunctionRef<void(const Sample<double>&)> observe) {
  return rollout(sc, g, observe);
}

RolloutStatus rollout_sampled_observed(
    const Scenario& sc, const Gains& g,
    FunctionRef<void(long, const State<double>&, const TargetSample&, detail::Held<double>&)> hook,
    FunctionRef<void(const Sample<double>&)> observe) {
  return rollout_sampled_with(sc, g, hook, observe);
}

}  // namespace ddtune

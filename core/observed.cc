// The scalar rollouts with a type-erased observer (core/rollout.h,
// rollout_observed and rollout_sampled_observed), compiled once here so that a
// caller's lambda does not instantiate the loop again (build time). The
// batched one is in core/observed_lanes.cc.
#include "core/rollout.h"

namespace ddtune {

// Both dispatch on the target's type at each call (detail::AnyTarget): one
// compiled loop each instead of one per target type; the same bits.
RolloutStatus rollout_observed(const Scenario& sc, const Gains& g, FunctionRef<void(const Sample<double>&)> observe) {
  return detail::rollout_any_target(sc, g, observe);
}

RolloutStatus rollout_sampled_observed(
    const Scenario& sc, const Gains& g,
    FunctionRef<void(long, const State<double>&, const TargetSample&, detail::Held<double>&)> hook,
    FunctionRef<void(const Sample<double>&)> observe) {
  const Plant p = plant_of(sc);
  const State<double> X0 = detail::initial_state<double>(sc);
  return detail::rollout_impl(sc, p, X0, detail::AnyTarget{&sc.target}, g, observe, &hook);
}

}  // namespace ddtune

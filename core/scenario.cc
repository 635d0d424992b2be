#include "core/scenario.h"

#include <cmath>

namespace ddtune {

std::optional<FieldError> validate(const Scenario& s) {
  if (auto e = validate(s.robot)) return e;
  if (auto e = validate(s.motor)) return e;
  if (auto e = validate(s.sim)) return e;
  if (s.deployment) {  // before the controller: its period comes from the deployment
    if (auto e = validate(*s.deployment, s.sim)) return e;
    const double period = 1.0 / s.deployment->rate_hz;
    if (s.controller.mode != ControllerMode::kSampled || std::abs(s.controller.period - period) > 1e-9 * period)
      return FieldError{{"controller", "mode"}, "must be sampled with period 1 / deployment.rate_hz when a deployment is given"};
  }
  if (auto e = validate(s.controller, s.sim)) return e;
  if (s.motor.inductance && s.sim.electrical_substeps == 0 &&
      !(automatic_substeps(s.motor, s.sim.dt, exponential_motor(s)) <= kMaxSubsteps))
    return FieldError{{"motor", "L_a"}, "with inductance, the automatic sub-step count (docs/MODEL.md section 8) must be at most " +
                                        std::to_string(kMaxSubsteps) + " (raise L_a, lower simulation.dt or set simulation.substeps)"};
  return std::nullopt;
}

Scenario deployed(Scenario s, const Deployment& d) {
  s.deployment = d;
  s.controller.mode = ControllerMode::kSampled;
  s.controller.period = 1.0 / d.rate_hz;
  return s;
}

Scenario idealised(Scenario s) {
  s.deployment.reset();
  s.controller.mode = ControllerMode::kContinuous;
  s.controller.period = 0;
  return s;
}

}  // namespace ddtune

#include "core/scenario.h"

namespace ddtune {

std::optional<FieldError> validate(const Scenario& s) {
  if (auto e = validate(s.robot)) return e;
  if (auto e = validate(s.motor)) return e;
  if (auto e = validate(s.sim)) return e;
  if (auto e = validate(s.controller, s.sim)) return e;
  if (s.motor.inductance && s.sim.electrical_substeps == 0 && !(automatic_substeps(s.motor, s.sim.dt) <= kMaxSubsteps))
    return FieldError{{"motor", "L_a"}, "with inductance, the automatic RK4 sub-step count ceil(10 dt R_a / L_a) must be at most " +
                                        std::to_string(kMaxSubsteps) + " (raise L_a, lower simulation.dt or set simulation.substeps)"};
  return std::nullopt;
}

}  // namespace ddtune

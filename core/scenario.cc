#include "core/scenario.h"

namespace ddtune {

std::optional<FieldError> validate(const Scenario& s) {
  if (auto e = validate(s.robot)) return e;
  if (auto e = validate(s.motor)) return e;
  if (auto e = validate(s.sim)) return e;
  if (auto e = validate(s.controller, s.sim)) return e;
  return std::nullopt;
}

}  // namespace ddtune

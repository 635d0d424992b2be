// One simulated run: robot, motor, controller options, integration options and
// target. The gains are passed separately, so tuners can vary them.
#pragma once

#include <optional>

#include "core/params.h"
#include "core/target.h"

namespace ddtune {

struct Scenario {
  RobotParams robot;
  MotorParams motor;
  ControllerOptions controller;
  SimOptions sim;
  Target target;
};

/// Validates every part of the scenario; the first error found, by field path.
std::optional<FieldError> validate(const Scenario& s);

}  // namespace ddtune

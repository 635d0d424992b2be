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
  /// How the controller runs on the robot (docs/MODEL.md section 6a); none: the
  /// idealised controller of `controller` (continuous, or sampled without
  /// latency, noise or current limit).
  std::optional<Deployment> deployment;
};

/// The inductive motor's fast states take exponential RK4 stages
/// (core/exponential.h): under a sampled controller, whose voltage is held
/// over each step, and without a driver current limit (which switches the
/// voltage inside a step: those runs keep classical RK4 sub-steps).
inline bool exponential_motor(const Scenario& s) {
  return s.motor.inductance && s.controller.mode == ControllerMode::kSampled &&
         !(s.deployment && s.deployment->current_limit > 0);
}

/// The scenario with the controller deployed as `d`: sampled every 1 / rate_hz.
Scenario deployed(Scenario s, const Deployment& d);
/// The scenario with the idealised controller: no deployment, the controller continuous.
Scenario idealised(Scenario s);

/// Validates every part of the scenario; the first error found, by field path.
std::optional<FieldError> validate(const Scenario& s);

}  // namespace ddtune

// The robot-relative default tuning problem (docs/TUNING.md, "The
// robot-relative problem"): what `tune`, `staircase` and `compare` solve for a
// configuration that gives only a robot and a motor.
//
// Every distance is a time at the robot's full speed v_max times v_max, every
// target speed a fraction of v_max, every duration a multiple of the settling
// limit 2 D / v_max + 2 s, every cost scale a fraction of what the scenario
// asks; so a robot twice as fast gets targets twice as far and twice as fast in
// the same times. The scenarios, all from rest at the origin, heading 0:
//
// | name | target | paper robot (v_max 9.04 m/s) |
// |---|---|---|
// | fixed_target | stationary, 0.782 v_max s away at 45 deg | (5, 5), as the paper's |
// | near | stationary, 0.25 v_max s away at -90 deg | (0, -2.26) |
// | mid | stationary, 2 v_max s away at 22.5 deg | (16.7, 6.9) |
// | far | stationary, 8 v_max s away at 135 deg (behind the robot) | (-51.2, 51.2) |
// | line | line from (0, 0.25 v_max s) along x at 0.5 v_max | 4.5 m/s |
// | sine | the paper's sine (Eq. 49) scaled: x_speed 0.1106 v_max, amplitude 0.553 v_max s | 1 m/s, 5 m |
//
// Stationary targets run for 1.25 times their settling limit; the line for 8 s
// and the sine for 15 s, their RMS errors counted from 4 s and 5 s on. A
// stationary target costs rms_error / D + settling_time / limit + overshoot /
// 0.05 + 0.25 saturation_fraction, a moving one rms_error / (0.1 s x its peak speed) + 0.25
// saturation_fraction; the requirements (cost/requirements.h) are the
// constraints.
#pragma once

#include "core/limits.h"
#include "cost/problem.h"

namespace ddtune {

/// The default problem on the robot, motor, controller options and dt of
/// `base` (its target, duration, initial state and metrics.from are replaced).
TuningProblem robot_relative_problem(const Scenario& base);

}  // namespace ddtune

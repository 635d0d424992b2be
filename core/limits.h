// What a robot can do: the speed, acceleration and turn-rate limits that make
// tuning problems and requirements robot-relative (docs/TUNING.md, "The
// robot-relative problem").
//
// With quasi-static motors at full voltage V_max the straight-line dynamics of
// docs/MODEL.md sections 4-5 are first order in v:
// @f[ m_{eff} \dot v = \frac{2}{R}\Big(\frac{N K_t}{R_a}\big(V_{max} - K_b g \frac{v}{R}\big) - b_v \frac{v}{R}\Big) @f]
// so the robot accelerates from rest at a_max = 2 N K_t V_max / (R_a R m_eff)
// towards the steady speed v_ss = R V_max / (K_b g + R_a b_v / (N K_t)), with
// the time constant tau_m = v_ss / a_max. Without friction v_ss is the no-load
// speed v_max of docs/MODEL.md section 5.
#pragma once

#include "core/params.h"

namespace ddtune {

struct RobotLimits {
  double v_max = 0;        ///< steady full-voltage speed, friction included [m/s]
  double v_no_load = 0;    ///< R V_max / (K_b g), docs/MODEL.md section 5's v_max (>= v_max) [m/s]
  double omega_max = 0;    ///< v_max / L, a spin on the spot [rad/s]
  double a_max = 0;        ///< acceleration from rest at V_max [m/s^2]
  double tau_m = 0;        ///< v_max / a_max, the mechanical time constant [s]
  double circle_rate = 0;  ///< Omega_c at 0.5 v_max (circle_rate_limit) [rad/s]
  double V_max = 0;        ///< supply voltage [V]
};

/// The limits of a valid robot and motor.
RobotLimits robot_limits(const RobotParams& robot, const MotorParams& motor);

/// The largest yaw rate Omega_c in [0, omega_max] such that every steady circle
/// at forward speed v and rate Omega <= Omega_c is within the supply voltage
/// (docs/MODEL.md section 10 step 5): with v' = omega' = 0 the dynamics (section 4)
/// need wheel torques tau_r + tau_l = -m_d d Omega^2 R and
/// tau_r - tau_l = m_d d Omega v R / L, and the motors (section 5) then need
/// V = R_a (tau + b_v w) / (N K_t) + K_b g w, w = (v +- L Omega) / R. Without CG
/// offset and friction this is (v_max - v) / L. 0 if even Omega = 0 is
/// infeasible (v above the steady speed).
double circle_rate_limit(const RobotParams& robot, const MotorParams& motor, double v);

/// The fastest time to cover a distance D from rest at full voltage, ignoring
/// braking: the first-order speed law above integrated until it has covered D.
double time_to_cover(const RobotLimits& lim, double distance);

}  // namespace ddtune

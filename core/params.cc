#include "core/params.h"

#include <cmath>
#include <string>

namespace ddtune {
namespace {

std::optional<FieldError> positive(const char* where, double x) {
  if (!std::isfinite(x)) return FieldError{where, "must be a finite number"};
  if (!(x > 0)) return FieldError{where, "must be > 0"};
  return std::nullopt;
}

std::optional<FieldError> non_negative(const char* where, double x) {
  if (!std::isfinite(x)) return FieldError{where, "must be a finite number"};
  if (!(x >= 0)) return FieldError{where, "must be >= 0"};
  return std::nullopt;
}

std::optional<FieldError> finite(const char* where, double x) {
  if (!std::isfinite(x)) return FieldError{where, "must be a finite number"};
  return std::nullopt;
}

// Runs the checks in order and returns the first failure.
template <typename... Checks>
std::optional<FieldError> first_error(Checks&&... checks) {
  std::optional<FieldError> err;
  ((err = err ? err : checks), ...);
  return err;
}

}  // namespace

long SimOptions::steps() const { return std::lround(duration / dt); }

double automatic_substeps(const MotorParams& m, double dt) { return std::ceil(dt * m.R_a / m.L_a / 0.1); }

std::optional<FieldError> validate(const RobotParams& r) {
  return first_error(positive("/robot/m_body", r.m_body), positive("/robot/m_wheel", r.m_wheel),
                     non_negative("/robot/I_body", r.I_body), non_negative("/robot/I_wheel", r.I_wheel),
                     non_negative("/robot/I_wheel_diam", r.I_wheel_diam),
                     non_negative("/robot/cg_offset", r.cg_offset), positive("/robot/wheel_radius", r.wheel_radius),
                     positive("/robot/half_track", r.half_track), positive("/robot/gear_ratio", r.gear_ratio),
                     non_negative("/robot/viscous_friction", r.viscous_friction));
}

std::optional<FieldError> validate(const MotorParams& m) {
  auto err = first_error(positive("/motor/R_a", m.R_a), non_negative("/motor/L_a", m.L_a),
                         positive("/motor/K_b", m.K_b), positive("/motor/K_t", m.K_t),
                         positive("/motor/V_max", m.V_max));
  if (err) return err;
  if (m.inductance && !(m.L_a > 0)) return FieldError{"/motor/L_a", "must be > 0 when inductance is true"};
  return std::nullopt;
}

std::optional<FieldError> validate(const Gains& g) {
  return first_error(finite("/controller/K1", g.K1), finite("/controller/K2", g.K2),
                     finite("/controller/K3", g.K3), finite("/controller/K4", g.K4),
                     finite("/controller/KP_tau", g.KP_tau), finite("/controller/KI_tau", g.KI_tau));
}

std::optional<FieldError> validate(const SimOptions& s) {
  auto err = first_error(positive("/simulation/dt", s.dt), positive("/simulation/duration", s.duration),
                         finite("/simulation/initial_state/x", s.initial_state.x),
                         finite("/simulation/initial_state/y", s.initial_state.y),
                         finite("/simulation/initial_state/phi", s.initial_state.phi),
                         finite("/simulation/initial_state/v", s.initial_state.v),
                         finite("/simulation/initial_state/omega", s.initial_state.omega),
                         positive("/simulation/arrival_radius", s.arrival_radius),
                         non_negative("/metrics/from", s.metrics_from));
  if (err) return err;
  const double n = std::round(s.duration / s.dt);
  if (n < 1) return FieldError{"/simulation/duration", "must be at least one step dt"};
  if (n > kMaxSteps) return FieldError{"/simulation/duration", "round(duration / dt) must be at most 1e9 steps"};
  if (s.output_every < 1) return FieldError{"/simulation/output_every", "must be >= 1"};
  if (s.metrics_from >= s.duration) return FieldError{"/metrics/from", "must be < simulation.duration"};
  if (s.electrical_substeps < 0 || s.electrical_substeps > kMaxSubsteps)
    return FieldError{"/simulation/substeps", "must be in [0, " + std::to_string(kMaxSubsteps) + "] (0 = automatic)"};
  return std::nullopt;
}

std::optional<FieldError> validate(const ControllerOptions& c, const SimOptions& s) {
  auto err = first_error(non_negative("/controller/heading_gate_radius", c.heading_gate_radius),
                         finite("/controller/K_aw", c.K_aw), non_negative("/controller/period", c.period));
  if (err) return err;
  if (c.law != ControlLaw::kNlpid && c.law != ControlLaw::kInvalid && c.integrator_init == IntegratorInit::kDerivativeConsistent)
    return FieldError{"/controller/integrator_init",
                      "derivative_consistent is the NL-PID's (controller.law nlpid); use zero with another law"};
  if (c.mode == ControllerMode::kSampled && c.period > 0) {
    // Bounded first, so that the ratio below is at most the step count (an
    // infinite ratio would pass the whole-multiple test).
    if (c.period > s.duration) return FieldError{"/controller/period", "must be at most simulation.duration"};
    const double ratio = c.period / s.dt;
    if (std::abs(ratio - std::round(ratio)) > 1e-9 * ratio || std::round(ratio) < 1)
      return FieldError{"/controller/period", "must be a whole multiple of simulation.dt"};
  }
  return std::nullopt;
}

double max_speed(const RobotParams& r, const MotorParams& m) {
  const double g = m.back_emf_through_gear ? r.gear_ratio : 1.0;
  return r.wheel_radius * m.V_max / (m.K_b * g);
}

double max_yaw_rate(const RobotParams& r, const MotorParams& m) { return max_speed(r, m) / r.half_track; }

}  // namespace ddtune

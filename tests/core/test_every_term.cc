// Checks that see every term (issue 30): the robot-limit formulas on robots
// where each term matters (viscous friction, R_a != 1, the back emf through the
// gear g = N and not, g = 1), the plant derivative's CG-offset terms at states
// where they are the whole answer, and the energy balance of a run with
// friction (electrical input = copper losses + friction losses + the change of
// kinetic energy) converging at the integrator's order.
#include <doctest/doctest.h>

#include <cmath>
#include <vector>

#include "core/limits.h"
#include "core/model.h"
#include "core/rollout.h"
#include "cost/requirements.h"
#include "cost/robot_problem.h"
#include "tests/support/fixtures.h"

using nlohmann::json;

namespace {

// A robot on which every term of the limits differs from its neighbours':
// friction, R_a = 2.7 ohm, K_b != K_t, a CG offset, wheel inertia.
ddtune::RobotParams every_term_robot() {
  ddtune::RobotParams r;
  r.m_body = 9.0;
  r.m_wheel = 0.4;
  r.I_body = 0.31;
  r.I_wheel = 0.0021;
  r.I_wheel_diam = 0.0011;
  r.cg_offset = 0.07;
  r.wheel_radius = 0.075;
  r.half_track = 0.19;
  r.gear_ratio = 21.0;
  r.viscous_friction = 0.35;
  return r;
}

ddtune::MotorParams every_term_motor(bool through_gear) {
  ddtune::MotorParams m;
  m.R_a = 2.7;
  m.L_a = 0.0;
  m.K_b = 0.021;
  m.K_t = 0.025;
  m.V_max = 18.0;
  m.back_emf_through_gear = through_gear;
  m.inductance = false;
  return m;
}

}  // namespace

TEST_CASE("every term: the robot limits match the hand formulas with friction, R_a != 1 and g = N or 1") {
  for (const bool through_gear : {true, false}) {
    CAPTURE(through_gear);
    const ddtune::RobotParams r = every_term_robot();
    const ddtune::MotorParams m = every_term_motor(through_gear);
    const ddtune::RobotLimits l = ddtune::robot_limits(r, m);
    const double g = through_gear ? r.gear_ratio : 1.0;
    const double m_eff = r.m_body + 2 * r.m_wheel + 2 * r.I_wheel / (r.wheel_radius * r.wheel_radius);
    // Steady state of N K_t (V - K_b g w) / R_a = b_v w: w = V / (K_b g + R_a b_v / (N K_t)).
    const double w_ss = m.V_max / (m.K_b * g + m.R_a * r.viscous_friction / (r.gear_ratio * m.K_t));
    const double v_max = r.wheel_radius * w_ss;
    const double v_no_load = r.wheel_radius * m.V_max / (m.K_b * g);
    const double a_max = 2 * r.gear_ratio * m.K_t * m.V_max / (m.R_a * r.wheel_radius * m_eff);
    CHECK(l.v_max == doctest::Approx(v_max).epsilon(1e-13));
    CHECK(l.v_no_load == doctest::Approx(v_no_load).epsilon(1e-13));
    CHECK(l.v_no_load > 1.01 * l.v_max);  // friction matters here: the two speeds differ
    CHECK(l.a_max == doctest::Approx(a_max).epsilon(1e-13));
    CHECK(l.omega_max == doctest::Approx(v_max / r.half_track).epsilon(1e-13));
    CHECK(l.tau_m == doctest::Approx(v_max / a_max).epsilon(1e-13));
    CHECK(l.V_max == m.V_max);
    // The distance law: s(t) = v (t - tau (1 - e^(-t / tau))) at the time for 2 m.
    const double t = ddtune::time_to_cover(l, 2.0);
    CHECK(v_max * (t - l.tau_m * (1 - std::exp(-t / l.tau_m))) == doctest::Approx(2.0).epsilon(1e-10));

    // The settle limit of a stationary target D away: 2 D / v_no_load + 2 (docs/TUNING.md).
    ddtune::Scenario sc;
    sc.robot = r;
    sc.motor = m;
    sc.target = ddtune::StationaryTarget{{3.0, 4.0}};
    sc.sim.initial_state = {};
    CHECK(ddtune::settle_limit(sc, l) == doctest::Approx(2 * 5.0 / v_no_load + 2).epsilon(1e-13));

    // The steady circle's voltage: at Omega = 0 it needs R_a b_v w / (N K_t) + K_b g w per motor.
    const double v = 0.5 * v_max;
    const double V0 = m.R_a * r.viscous_friction * (v / r.wheel_radius) / (r.gear_ratio * m.K_t) +
                      m.K_b * g * v / r.wheel_radius;
    CHECK(V0 < m.V_max);
    CHECK(l.circle_rate > 0);
    CHECK(l.circle_rate < l.omega_max);
  }
}

TEST_CASE("every term: the plant derivative's CG-offset terms, alone, at v = 0 and at omega v != 0") {
  const ddtune::RobotParams r = every_term_robot();
  for (const bool through_gear : {true, false}) {
    CAPTURE(through_gear);
    const ddtune::MotorParams m = every_term_motor(through_gear);
    const ddtune::Plant p(r, m, ddtune::ControllerOptions{});
    for (const auto& vw : std::vector<std::pair<double, double>>{{0.0, 1.0}, {0.6, 1.3}, {-0.4, -2.1}}) {
      const double v = vw.first, omega = vw.second;
      CAPTURE(v);
      CAPTURE(omega);
      ddtune::State<double> X{};
      X[ddtune::kV] = v;
      X[ddtune::kOmega] = omega;
      X[ddtune::kPhi] = 0.3;
      // The voltages that give zero wheel torque: the current cancels the friction exactly.
      const double w_r = (v + r.half_track * omega) / r.wheel_radius, w_l = (v - r.half_track * omega) / r.wheel_radius;
      const double g = through_gear ? r.gear_ratio : 1.0;
      auto zero_torque_voltage = [&](double w) {
        return m.R_a * (r.viscous_friction * w / (r.gear_ratio * m.K_t)) + m.K_b * g * w;
      };
      const ddtune::State<double> d = ddtune::plant_derivative(p, X, std::cos(0.3), std::sin(0.3), zero_torque_voltage(w_r),
                                                               zero_torque_voltage(w_l), 0.0, 0.0);
      const double m_eff = r.m_body + 2 * r.m_wheel + 2 * r.I_wheel / (r.wheel_radius * r.wheel_radius);
      const double I_eff = r.I_body + r.m_body * r.cg_offset * r.cg_offset + 2 * r.m_wheel * r.half_track * r.half_track +
                           2 * r.I_wheel_diam +
                           2 * r.half_track * r.half_track * r.I_wheel / (r.wheel_radius * r.wheel_radius);
      const double md = r.m_body * r.cg_offset;
      CHECK(d[ddtune::kV] == doctest::Approx(md * omega * omega / m_eff).epsilon(1e-11).scale(1e-14));
      CHECK(d[ddtune::kOmega] == doctest::Approx(-md * omega * v / I_eff).epsilon(1e-11).scale(1e-14));
      CHECK(d[ddtune::kX] == doctest::Approx(v * std::cos(0.3)));
      CHECK(d[ddtune::kY] == doctest::Approx(v * std::sin(0.3)));
      CHECK(d[ddtune::kPhi] == omega);
    }
  }
}

namespace {

// sum over a run of (electrical input - copper - friction) - (kinetic energy
// change), trapezoid over the samples, relative to the input energy.
double energy_imbalance(double dt) {
  ddtune::Config cfg = ddtune::test::paper_config(
      {{"robot", {{"viscous_friction", 0.002}}},
       {"motor", {{"K_b", 0.0125}, {"K_t", 0.0125}, {"back_emf_through_gear", true}}},
       {"simulation", {{"dt", dt}, {"duration", 3.0}}},
       {"target", {{"type", "stationary"}, {"position", {1.5, 1.0}}}}});
  cfg.gains = {0.03, 6.0, 0.1, 0.1, 1.0, 0.5};
  const ddtune::Scenario& sc = cfg.scenario;
  const ddtune::Plant p(sc.robot, sc.motor, sc.controller);
  const double Ra = sc.motor.R_a, bv = sc.robot.viscous_friction;
  double input = 0, copper = 0, friction = 0, prev_in = 0, prev_cu = 0, prev_fr = 0, ke0 = 0, ke1 = 0;
  bool first = true;
  const ddtune::RolloutStatus st = ddtune::rollout_observed(sc, cfg.gains, [&](const ddtune::Sample<double>& s) {
    const double v = s.X[ddtune::kV], om = s.X[ddtune::kOmega];
    const double w_r = (v + p.L * om) / p.R, w_l = (v - p.L * om) / p.R;
    const double in = s.u.V_r * s.motor.i_r + s.u.V_l * s.motor.i_l;
    const double cu = Ra * (s.motor.i_r * s.motor.i_r + s.motor.i_l * s.motor.i_l);
    const double fr = bv * (w_r * w_r + w_l * w_l);
    const double ke = 0.5 * p.mass_eff * v * v + 0.5 * p.inertia_eff * om * om;
    if (first) {
      ke0 = ke;
      first = false;
    } else {
      input += 0.5 * dt * (in + prev_in);
      copper += 0.5 * dt * (cu + prev_cu);
      friction += 0.5 * dt * (fr + prev_fr);
    }
    prev_in = in;
    prev_cu = cu;
    prev_fr = fr;
    ke1 = ke;
  });
  REQUIRE_FALSE(st.diverged);
  REQUIRE(input > 0);
  REQUIRE(friction > 0.01 * input);  // the friction term is a real part of the balance
  return std::abs(input - copper - friction - (ke1 - ke0)) / input;
}

}  // namespace

TEST_CASE("every term: with friction the energy balances, input = copper + friction + kinetic change, at order 2") {
  // The balance is exact for the model; the trapezoid over the samples is
  // second order, so the imbalance falls about 4 times per halving of dt.
  const double e1 = energy_imbalance(0.004), e2 = energy_imbalance(0.002), e3 = energy_imbalance(0.001);
  MESSAGE("energy imbalance (relative): " << e1 << ", " << e2 << ", " << e3);
  CHECK(e1 < 1e-3);
  CHECK(e2 / e1 < 0.35);
  CHECK(e2 / e1 > 0.15);
  CHECK(e3 / e2 < 0.35);
  CHECK(e3 / e2 > 0.15);
}

TEST_CASE("every term: the steady-circle rate limit puts one motor exactly at V_max, the CG offset's torques included") {
  const ddtune::RobotParams r = every_term_robot();
  for (const bool through_gear : {true, false}) {
    CAPTURE(through_gear);
    const ddtune::MotorParams m = every_term_motor(through_gear);
    const ddtune::RobotLimits l = ddtune::robot_limits(r, m);
    const double v = 0.5 * l.v_max, g = through_gear ? r.gear_ratio : 1.0, md = r.m_body * r.cg_offset;
    // The largest motor voltage a steady circle at (v, W) needs, written out from docs/MODEL.md 4-5.
    auto worst_voltage = [&](double W) {
      const double sum = -md * W * W * r.wheel_radius, diff = md * W * v * r.wheel_radius / r.half_track;
      double worst = 0;
      for (const double side : {1.0, -1.0}) {
        const double tau = (sum + side * diff) / 2, w = (v + side * r.half_track * W) / r.wheel_radius;
        worst = std::max(worst, std::abs(m.R_a * (tau + r.viscous_friction * w) / (r.gear_ratio * m.K_t) + m.K_b * g * w));
      }
      return worst;
    };
    REQUIRE(l.circle_rate > 0);
    REQUIRE(l.circle_rate < l.omega_max);
    CHECK(worst_voltage(l.circle_rate) == doctest::Approx(m.V_max).epsilon(1e-9));
    CHECK(worst_voltage(0.999 * l.circle_rate) < m.V_max);
  }
}

TEST_CASE("every term: the robot-relative step scenarios settle within 2 t_full + 2 s and run 1.25 times that") {
  ddtune::Scenario base;
  base.robot = every_term_robot();
  base.motor = every_term_motor(true);
  const ddtune::RobotLimits l = ddtune::robot_limits(base.robot, base.motor);
  const ddtune::TuningProblem p = ddtune::robot_relative_problem(base);
  int steps = 0;
  for (const ddtune::CostScenario& cs : p.scenarios) {
    const auto* t = std::get_if<ddtune::StationaryTarget>(&cs.scenario.target);
    if (!t) continue;
    CAPTURE(cs.name);
    const double t_full = std::hypot(t->position[0], t->position[1]) / l.v_max;
    for (const ddtune::CostTerm& term : cs.terms)
      if (term.metric == ddtune::MetricId::kSettlingTime) {
        CHECK(term.scale == doctest::Approx(2 * t_full + 2).epsilon(1e-12));
        CHECK(cs.scenario.sim.duration == doctest::Approx(1.25 * (2 * t_full + 2)).epsilon(1e-12));
        ++steps;
      }
  }
  CHECK(steps >= 2);
}

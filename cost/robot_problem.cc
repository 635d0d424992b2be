#include "cost/robot_problem.h"

#include <cmath>

#include "core/base/detmath.h"

#include "cost/requirements.h"

namespace ddtune {

namespace {

constexpr double kPi = 3.14159265358979323846;

Scenario at_rest(const Scenario& base, Target target, double duration, double from) {
  Scenario s = base;
  s.target = std::move(target);
  s.sim.duration = duration;
  s.sim.initial_state = InitialState{};
  s.sim.metrics_from = from;
  return s;
}

CostScenario stationary(const Scenario& base, const RobotLimits& lim, const char* name, double t_full, double bearing) {
  const double D = t_full * lim.v_max;
  const double settle = 2.0 * t_full + 2.0;
  const double duration = 1.25 * settle;
  CostScenario cs;
  cs.name = name;
  cs.scenario = at_rest(base, StationaryTarget{{D * det::cos(bearing), D * det::sin(bearing)}}, duration, 0.0);
  cs.terms = {{MetricId::kRmsError, 1.0, D},
              {MetricId::kSettlingTime, 1.0, settle},
              {MetricId::kOvershoot, 1.0, 0.05},
              {MetricId::kSaturationFraction, 0.25, 1.0}};
  return cs;
}

CostScenario moving(const Scenario& base, const char* name, Target target, double duration,
                    double from) {
  CostScenario cs;
  cs.name = name;
  cs.scenario = at_rest(base, std::move(target), duration, from);
  const double v_peak = peak_target_speed(cs.scenario);
  cs.terms = {{MetricId::kRmsError, 1.0, 0.1 * v_peak}, {MetricId::kSaturationFraction, 0.25, 1.0}};
  return cs;
}

}  // namespace

TuningProblem robot_relative_problem(const Scenario& base) {
  const RobotLimits lim = robot_limits(base.robot, base.motor);
  const double v = lim.v_max;
  TuningProblem p;
  p.scenarios.push_back(stationary(base, lim, "fixed_target", 0.782, kPi / 4));
  p.scenarios.push_back(stationary(base, lim, "near", 0.25, -kPi / 2));
  p.scenarios.push_back(stationary(base, lim, "mid", 2.0, kPi / 8));
  p.scenarios.push_back(stationary(base, lim, "far", 8.0, 3 * kPi / 4));
  p.scenarios.push_back(moving(base, "line", LineTarget{{0.0, 0.25 * v}, 0.5 * v, 0.0}, 8.0, 4.0));
  p.scenarios.push_back(
      moving(base, "sine", SineTarget{0.1106 * v, 0.553 * v, 0.2 * kPi, kPi / 4, 0.0, 0.0}, 15.0, 5.0));
  return p;
}

}  // namespace ddtune

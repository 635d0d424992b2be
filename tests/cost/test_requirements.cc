// Requirements and the robot-relative problem (cost/requirements.h,
// cost/robot_problem.h): hand-computed margins, scaling with the robot.
#include <doctest/doctest.h>

#include <cmath>

#include "cost/requirements.h"
#include "cost/robot_problem.h"
#include "tests/support/fixtures.h"

using namespace ddtune;

namespace {

/// One stationary scenario with hand-set metrics, to check requirements on.
struct RequirementCase {
  TuningProblem p;
  Evaluation<double> e;
  RequirementCase() {
    const Config cfg = test::paper_config(nlohmann::json::object());
    p.scenarios.push_back({"a", cfg.scenario, 1.0, {}});
    p.scenarios.push_back({"b", cfg.scenario, 1.0, {}});
    e.metrics.resize(2);
    e.status.resize(2);
    e.metrics[0].settling_time = 3.0;
    e.metrics[0].overshoot = 0.02;
    e.metrics[0].saturation_fraction = 0.6;
    e.metrics[1].settling_time = std::nullopt;  // never settled
    e.metrics[1].overshoot = 0.0;
  }
};

}  // namespace

TEST_CASE("requirements: value, limit, margin and pass by hand") {
  RequirementCase c;
  const std::vector<Requirement> reqs = {{"settling_time", 4.0, -1}, {"overshoot", 0.05, 0}, {"saturation_fraction", 0.5, 0}};
  const auto r = check_requirements(c.p, reqs, c.e);
  REQUIRE(r.size() == 4);  // settling on both scenarios, then one each
  CHECK(r[0].scenario == "a");
  CHECK(*r[0].value == 3.0);
  CHECK(*r[0].margin == doctest::Approx(0.25));  // (4 - 3) / 4
  CHECK(r[0].pass);
  CHECK(r[1].scenario == "b");
  CHECK_FALSE(r[1].value.has_value());  // a time that never came fails with a null value
  CHECK_FALSE(r[1].margin.has_value());
  CHECK_FALSE(r[1].pass);
  CHECK(*r[2].margin == doctest::Approx(0.6));  // (0.05 - 0.02) / 0.05
  CHECK(r[2].pass);
  CHECK(*r[3].margin == doctest::Approx(-0.2));  // (0.5 - 0.6) / 0.5
  CHECK_FALSE(r[3].pass);
  CHECK_FALSE(all_pass(r));
}

TEST_CASE("requirements: divergence fails every requirement and 'diverged' counts it") {
  RequirementCase c;
  c.e.status[0].diverged = true;
  const auto r = check_requirements(c.p, {{"diverged", 0.0, -1}, {"overshoot", 0.05, 0}}, c.e);
  REQUIRE(r.size() == 3);
  CHECK(*r[0].value == 1.0);
  CHECK(*r[0].margin == -1.0);  // limit 0: margin = limit - value
  CHECK_FALSE(r[0].pass);
  CHECK(*r[1].value == 0.0);
  CHECK(r[1].pass);
  CHECK_FALSE(r[2].value.has_value());  // overshoot of a diverged run
  CHECK_FALSE(r[2].pass);
}

TEST_CASE("requirements: a metric that does not apply is not checked; constraints are tightened") {
  RequirementCase c;
  c.e.metrics[1].overshoot = std::nullopt;  // e.g. a moving target
  CHECK(check_requirements(c.p, {{"overshoot", 0.05, -1}}, c.e).size() == 1);
  const auto cons = requirement_constraints({{"settling_time", 4.0, 1}, {"saturation_fraction", 0.5, -1},
                                             {"diverged", 0.0, -1}}, 0.15);
  REQUIRE(cons.size() == 2);  // "diverged" needs no constraint
  CHECK(cons[0].max == doctest::Approx(3.4));
  CHECK(cons[0].scenario == 1);
  CHECK(cons[1].max == doctest::Approx(0.5 * 0.95));  // a third of the margin on saturation
}

TEST_CASE("robot-relative problem: a robot twice as fast gets scenarios twice as fast") {
  const Config slow = test::paper_config(nlohmann::json::object());
  // Doubling V_max doubles the no-load speed (and the acceleration).
  const Config fast = test::paper_config({{"motor", {{"V_max", 24.0}}}});
  const RobotLimits ls = robot_limits(slow.scenario.robot, slow.scenario.motor);
  const RobotLimits lf = robot_limits(fast.scenario.robot, fast.scenario.motor);
  REQUIRE(lf.v_max == doctest::Approx(2 * ls.v_max));
  const TuningProblem a = robot_relative_problem(slow.scenario), b = robot_relative_problem(fast.scenario);
  REQUIRE(a.scenarios.size() == b.scenarios.size());
  for (std::size_t i = 0; i < a.scenarios.size(); ++i) {
    CAPTURE(a.scenarios[i].name);
    const Scenario &sa = a.scenarios[i].scenario, &sb = b.scenarios[i].scenario;
    CHECK(sa.sim.duration == sb.sim.duration);  // the same times
    CHECK(peak_target_speed(sb) == doctest::Approx(2 * peak_target_speed(sa)));
    for (double t : {0.0, 1.0, 2.5}) {
      const TargetSample ta = evaluate(sa.target, t), tb = evaluate(sb.target, t);
      CHECK(tb.x == doctest::Approx(2 * ta.x));  // twice as far
      CHECK(tb.y == doctest::Approx(2 * ta.y));
    }
  }
  // The paper robot's fixed target is the paper's (5, 5).
  const auto& fixed = std::get<StationaryTarget>(a.scenarios[0].scenario.target);
  CHECK(fixed.position[0] == doctest::Approx(5.0).epsilon(1e-3));
  CHECK(fixed.position[1] == doctest::Approx(5.0).epsilon(1e-3));
  // Default requirements: settle within 2 D / v + 2 s, the same for both robots.
  const auto ra = default_requirements(a, ls), rb = default_requirements(b, lf);
  REQUIRE(ra.size() == rb.size());
  CHECK(ra[0].metric == "settling_time");
  CHECK(ra[0].limit == doctest::Approx(2 * 0.782 + 2).epsilon(1e-3));
  for (std::size_t i = 0; i < ra.size(); ++i) CHECK(ra[i].limit == doctest::Approx(rb[i].limit * (ra[i].metric == "rms_error" ? 0.5 : 1.0)));
}

TEST_CASE("robot limits: hand-computed for a frictionless robot and with friction") {
  RobotParams r;
  r.m_body = 8;
  r.m_wheel = 1;
  r.wheel_radius = 0.1;
  r.half_track = 0.2;
  r.gear_ratio = 10;
  MotorParams m;
  m.R_a = 1;
  m.K_b = m.K_t = 0.05;
  m.V_max = 12;
  RobotLimits l = robot_limits(r, m);
  CHECK(l.v_max == doctest::Approx(0.1 * 12 / (0.05 * 10)));  // 2.4 m/s
  CHECK(l.a_max == doctest::Approx(2 * 10 * 0.05 * 12 / (1 * 0.1 * 10)));  // 12 m/s^2, m_eff = 10 kg
  CHECK(l.tau_m == doctest::Approx(0.2));
  CHECK(l.circle_rate == doctest::Approx((2.4 - 1.2) / 0.2));
  // 2.4 (t - 0.2 (1 - exp(-t / 0.2))) = 2.4 m at t = 1.2 - 0.2 exp(-6) (to 1e-6).
  CHECK(time_to_cover(l, 2.4) == doctest::Approx(1.2 - 0.2 * std::exp(-6.0)).epsilon(1e-5));
  r.viscous_friction = 0.01;
  l = robot_limits(r, m);
  // Steady state N K_t (V - K_b N w) / R_a = b_v w: w = 12 / (0.5 + 0.01 / 0.5) rad/s.
  CHECK(l.v_max == doctest::Approx(0.1 * 12 / 0.52));
  CHECK(l.v_no_load == doctest::Approx(2.4));
}

TEST_CASE("robust objectives: mean, CVaR and worst of per-sample costs by hand") {
  // Two scenarios x four samples, weights already divided by N = 4 (as robust_problem makes them).
  TuningProblem p;
  p.samples = 4;
  const Config cfg = test::paper_config(nlohmann::json::object());
  for (int s = 0; s < 2; ++s)
    for (int k = 0; k < 4; ++k) {
      p.scenarios.push_back({"s", cfg.scenario, 0.25, {}});
      p.sample_of.push_back(k);
    }
  // Per-sample sums of the scenario costs: 1 + 2, 3 + 0, 10 + 1, 4 + 4 -> 3, 3, 11, 8.
  const std::vector<double> c = {1, 3, 10, 4, 2, 0, 1, 4};
  p.robust.kind = RobustObjective::kWorst;
  CHECK(detail::robust_cost(p, c) == doctest::Approx(11.0));
  p.robust.kind = RobustObjective::kCvar;
  p.robust.alpha = 0.5;  // the worst ceil(0.5 x 4) = 2 samples: (11 + 8) / 2
  CHECK(detail::robust_cost(p, c) == doctest::Approx(9.5));
  p.robust.alpha = 0.9;  // ceil(0.4) = 1: the worst
  CHECK(detail::robust_cost(p, c) == doctest::Approx(11.0));
  CHECK(describe(p.robust) == "CVaR(0.9)");
}

TEST_CASE("default requirements of a deployed problem: no relay (chatter <= 1 reversal/s, variation <= 3 %), the current limit with 5 %") {
  // The values docs/TUNING.md states, written out here so that a changed
  // constant fails a test rather than silently moving every verdict.
  const Config cfg = test::paper_config(nlohmann::json::object());
  const RobotLimits lim = robot_limits(cfg.scenario.robot, cfg.scenario.motor);
  TuningProblem ideal = robot_relative_problem(cfg.scenario);
  TuningProblem deployed_p = ideal;
  Deployment d;
  d.rate_hz = 200;
  d.latency_s = 0.005;
  d.current_limit = 20.0;
  for (CostScenario& cs : deployed_p.scenarios) cs.scenario = deployed(cs.scenario, d);
  auto limits_of = [](const std::vector<Requirement>& rs, const std::string& metric) {
    std::vector<std::pair<int, double>> v;
    for (const Requirement& r : rs)
      if (r.metric == metric) v.emplace_back(r.scenario, r.limit);
    return v;
  };
  const auto ri = default_requirements(ideal, lim), rd = default_requirements(deployed_p, lim);
  CHECK(limits_of(ri, "chatter").empty());  // the idealised controller has no such requirement
  CHECK(limits_of(ri, "voltage_variation").empty());
  CHECK(limits_of(ri, "peak_current").empty());
  const std::size_t n = deployed_p.scenarios.size();
  for (const char* metric : {"chatter", "voltage_variation", "peak_current"}) {
    CAPTURE(metric);
    const auto v = limits_of(rd, metric);
    REQUIRE(v.size() == n);  // one per scenario
    for (std::size_t i = 0; i < n; ++i) {
      CHECK(v[i].first == static_cast<int>(i));
      const double expected = std::string(metric) == "chatter" ? 1.0 : std::string(metric) == "voltage_variation" ? 0.03 : 21.0;
      CHECK(v[i].second == doctest::Approx(expected).epsilon(1e-15));
    }
  }
  // Without a current limit, no peak_current requirement.
  d.current_limit = 0;
  TuningProblem no_limit = ideal;
  for (CostScenario& cs : no_limit.scenarios) cs.scenario = deployed(cs.scenario, d);
  CHECK(limits_of(default_requirements(no_limit, lim), "peak_current").empty());
  CHECK(limits_of(default_requirements(no_limit, lim), "chatter").size() == n);
}

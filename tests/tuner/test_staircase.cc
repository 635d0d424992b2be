// The automated six-step procedure (tuner/search/staircase.h, docs/MODEL.md section 10).
#include <doctest/doctest.h>

#include <algorithm>
#include <omp.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/model.h"
#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tuner/eval/result_json.h"
#include "tuner/search/staircase.h"

using namespace ddtune;

namespace {

/// Round numbers so that the step-1 design can be done by hand: mass 10 kg,
/// R = 0.1 m, N K_t = 1 N m/A, K_b g = 1 V s/rad, R_a = 1 ohm, no CG offset.
RobotParams simple_robot() {
  RobotParams r;
  r.m_body = 9;
  r.m_wheel = 0.5;
  r.I_body = 1;
  r.wheel_radius = 0.1;
  r.half_track = 0.2;
  r.gear_ratio = 10;
  return r;
}
MotorParams simple_motor() {
  MotorParams m;
  m.R_a = 1;
  m.L_a = 1e-3;
  m.K_b = 0.1;
  m.K_t = 0.1;
  m.V_max = 12;
  m.back_emf_through_gear = true;  // K_b g = 0.1 * 10 = 1
  return m;
}

/// The literal (one-pass, unguarded) staircase on the paper robot.
StaircaseResult paper_staircase(long budget) {
  const Config cfg = test::paper_config(nlohmann::json::object());
  StaircaseOptions o;
  o.budget_per_step = budget;
  o.literal = true;
  return run_staircase(cfg.scenario, cfg.gains, o);
}

}  // namespace

TEST_CASE("the step-1 SIMC design matches the hand derivation") {
  SUBCASE("no friction, no wheel inertia") {
    // K = R / (K_b g) = 0.1; tau_m = R^2 m R_a / (2 N K_t K_b g) = 0.01 * 10 / 2 = 0.05 s;
    // tau_c = 0.025 s, Kc = tau_m / (K tau_c) = 20, tau_I = min(0.05, 0.1) = 0.05 s;
    // with K3 = 4: KP_tau = 20 / 4 = 5, KI_tau = 20 / (0.05 * 4) = 100.
    const SimcDesign d = simc_speed_loop(simple_robot(), simple_motor(), 4.0);
    CHECK(d.K == doctest::Approx(0.1).epsilon(1e-12));
    CHECK(d.tau_m == doctest::Approx(0.05).epsilon(1e-12));
    CHECK(d.tau_c == doctest::Approx(0.025).epsilon(1e-12));
    CHECK(d.Kc == doctest::Approx(20).epsilon(1e-12));
    CHECK(d.tau_I == doctest::Approx(0.05).epsilon(1e-12));
    CHECK(d.KP_tau == doctest::Approx(5).epsilon(1e-12));
    CHECK(d.KI_tau == doctest::Approx(100).epsilon(1e-12));
  }
  SUBCASE("viscous friction and wheel inertia") {
    // I_w = 0.005: m_eff = 10 + 2 * 0.005 / 0.01 = 11; b_v = 0.1: N K_t K_b g + b_v R_a = 1.1.
    // K = N K_t R / 1.1 = 1/11; tau_m = 0.01 * 11 * 1 / (2 * 1.1) = 0.05 s;
    // Kc = 2 / K = 22, tau_I = 0.05 s; K3 = 4: KP_tau = 5.5, KI_tau = 22 / 0.2 = 110.
    RobotParams r = simple_robot();
    r.I_wheel = 0.005;
    r.viscous_friction = 0.1;
    const SimcDesign d = simc_speed_loop(r, simple_motor(), 4.0);
    CHECK(d.K == doctest::Approx(1.0 / 11).epsilon(1e-12));
    CHECK(d.tau_m == doctest::Approx(0.05).epsilon(1e-12));
    CHECK(d.Kc == doctest::Approx(22).epsilon(1e-12));
    CHECK(d.KP_tau == doctest::Approx(5.5).epsilon(1e-12));
    CHECK(d.KI_tau == doctest::Approx(110).epsilon(1e-12));
  }
}

TEST_CASE("the SIMC plant K / (tau_m s + 1) is the model's straight-line speed dynamics") {
  // On a line with equal voltages: v' = (K V - v) / tau_m exactly (quasi-static motors).
  const Config cfg = test::paper_config(nlohmann::json::object());
  RobotParams friction = simple_robot();
  friction.viscous_friction = 0.1;
  friction.cg_offset = 0.05;  // does not act at omega = 0
  const std::vector<std::pair<RobotParams, MotorParams>> robots = {
      {cfg.scenario.robot, cfg.scenario.motor}, {simple_robot(), simple_motor()}, {friction, simple_motor()}};
  for (const auto& [robot, motor] : robots) {
    const Plant p(robot, motor, ControllerOptions{});
    const SimcDesign d = simc_speed_loop(robot, motor, 1.0);
    for (double v : {0.0, 0.3, 1.7}) {
      State<double> X{};
      X[kV] = v;
      const double V = 5.0;
      const State<double> dX = plant_derivative(p, X, 1.0, 0.0, V, V, 0.0, 0.0);
      CHECK(dX[kV] == doctest::Approx((d.K * V - v) / d.tau_m).epsilon(1e-12));
      CHECK(dX[kOmega] == 0.0);
    }
  }
}

TEST_CASE("circle_rate_limit is (v_max - v) / L without CG offset and friction") {
  const RobotParams r = simple_robot();
  const MotorParams m = simple_motor();
  const double v_max = max_speed(r, m);  // 0.1 * 12 / 1 = 1.2 m/s
  REQUIRE(v_max == doctest::Approx(1.2));
  for (double v : {0.0, 0.3, 0.6}) CHECK(circle_rate_limit(r, m, v) == doctest::Approx((v_max - v) / r.half_track));
  CHECK(circle_rate_limit(r, m, 1.3) == 0.0);  // faster than the no-load speed
  RobotParams offset = r;
  offset.cg_offset = 0.05;  // the centripetal term makes the limit lower
  CHECK(circle_rate_limit(offset, m, 0.6) < (v_max - 0.6) / r.half_track);
}

TEST_CASE("the literal staircase on the paper robot: six steps, each no worse on its own criterion") {
  const StaircaseResult res = paper_staircase(20);
  REQUIRE(res.steps.size() == 6);
  const std::vector<std::vector<std::string>> tuned = {
      {"KP_tau", "KI_tau"}, {"K1"}, {"K3"}, {"K2"}, {"K4"}, {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"}};
  const Config cfg = test::paper_config(nlohmann::json::object());
  Gains prev = cfg.gains;
  long evaluations = 0;
  for (std::size_t i = 0; i < res.steps.size(); ++i) {
    const StaircaseStep& s = res.steps[i];
    CAPTURE(s.number);
    CHECK(s.number == static_cast<int>(i) + 1);
    CHECK(s.gains_tuned == tuned[i]);
    CHECK(std::isfinite(s.cost_before));
    CHECK(s.cost_after <= s.cost_before);
    CHECK(s.evaluations > 0);
    CHECK(!s.criterion.empty());
    CHECK(!s.method.empty());
    CHECK(s.scenario.at("target").contains("type"));
    CHECK(s.scenario.at("duration").get<double>() > 0);
    // The step starts where the previous one ended and changes only its own gains.
    for (int k = 0; k < Gains::kSize; ++k) {
      CHECK(s.before[k] == prev[k]);
      bool is_tuned = false;
      for (const std::string& n : s.gains_tuned) is_tuned = is_tuned || n == Gains::kNames[static_cast<std::size_t>(k)];
      if (!is_tuned) CHECK(s.after[k] == s.before[k]);
    }
    prev = s.after;
    evaluations += s.evaluations;
  }
  for (int k = 0; k < Gains::kSize; ++k) CHECK(res.final_gains[k] == prev[k]);
  CHECK(res.evaluations == evaluations);
  // The 1-D steps use the grid (start + 9 points) and stay within their budget.
  for (std::size_t i = 1; i < 5; ++i) {
    CHECK(res.steps[i].evaluations >= 10);
    CHECK(res.steps[i].evaluations <= 20);
  }
  // Scenario scaling: step 2 at 0.1 v_max, step 3 at 0.9 v_max, step 5 a circle through the robot.
  const double v_max = max_speed(cfg.scenario.robot, cfg.scenario.motor);
  CHECK(res.steps[1].scenario.at("target").at("speed").get<double>() == doctest::Approx(0.1 * v_max));
  CHECK(res.steps[2].scenario.at("target").at("speed").get<double>() == doctest::Approx(0.9 * v_max));
  const nlohmann::json& circle = res.steps[4].scenario.at("target");
  CHECK(circle.at("type") == "circle");
  CHECK(circle.at("center")[1].get<double>() == doctest::Approx(circle.at("radius").get<double>()));
  CHECK(circle.at("rate").get<double>() * circle.at("radius").get<double>() == doctest::Approx(0.5 * v_max));
  const nlohmann::json& sine = res.steps[5].scenario.at("target");
  const double max_speed_sine = std::hypot(sine.at("x_speed").get<double>(),
                                           sine.at("amplitude").get<double>() * sine.at("omega").get<double>());
  CHECK(max_speed_sine == doctest::Approx(0.9 * v_max));
}

TEST_CASE("run_staircase is deterministic and independent of the thread count") {
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const StaircaseResult a = paper_staircase(16);
  omp_set_num_threads(2);
  const StaircaseResult b = paper_staircase(16);
  omp_set_num_threads(threads);
  REQUIRE(a.steps.size() == b.steps.size());
  for (std::size_t i = 0; i < a.steps.size(); ++i) {
    CAPTURE(i);
    for (int k = 0; k < Gains::kSize; ++k) CHECK(a.steps[i].after[k] == b.steps[i].after[k]);  // bit for bit
    CHECK(a.steps[i].cost_after == b.steps[i].cost_after);
    CHECK(a.steps[i].evaluations == b.steps[i].evaluations);
  }
  for (int k = 0; k < Gains::kSize; ++k) CHECK(a.final_gains[k] == b.final_gains[k]);
}

TEST_CASE("the guarded staircase beats the paper's gains on the paper robot's combined problem") {
  // The paper robot with the tuning defaults, its robot-relative problem and requirements.
  const Config cfg = load_tuning_config(test::source_path("experiments/robots/paper.json"));
  const TuningSetup setup = parse_tuning(cfg);
  StaircaseOptions o;
  o.check = &setup.problem;
  const StaircaseResult guarded = run_staircase(cfg.scenario, cfg.gains, o);
  const double paper = evaluate(setup.problem, cfg.gains).cost;
  const double final_cost = evaluate(setup.problem, guarded.final_gains).cost;
  MESSAGE("combined cost: paper gains " << paper << ", guarded staircase " << final_cost << " after "
                                        << guarded.sweeps << " sweeps, " << guarded.evaluations << " evaluations");
  CHECK(final_cost < 0.5 * paper);
  // Sweeps are recorded in order, six steps each, until one improved nothing.
  REQUIRE(guarded.steps.size() == 6 * static_cast<std::size_t>(guarded.sweeps));
  for (std::size_t i = 0; i < guarded.steps.size(); ++i) {
    CHECK(guarded.steps[i].sweep == static_cast<int>(i / 6) + 1);
    CHECK(guarded.steps[i].number == static_cast<int>(i % 6) + 1);
    // A step never makes its guarded score worse: feasible first, then merit.
    const nlohmann::json& d = guarded.steps[i].details;
    CHECK(d.at("guarded_merit_after").get<double>() <= d.at("guarded_merit_before").get<double>() * (1 + 1e-12));
    // A step that raised its own cost says which guard made up for it, and only then.
    const StaircaseStep& st = guarded.steps[i];
    CAPTURE(st.accepted_because);
    const bool rose = st.accepted && st.cost_after > st.cost_before;
    CHECK(st.accepted_because.empty() == !rose);
    if (rose) {
      CHECK(st.accepted_because.rfind("its own cost rose by ", 0) == 0);
      CHECK(st.accepted_because.find("the penalty on the guards' violations fell by") != std::string::npos);
      // The guard is named: an earlier step's criterion or one of the check's requirements.
      CHECK((st.accepted_because.find("the check's ") != std::string::npos ||
             st.accepted_because.find("'s criterion (") != std::string::npos));
    }
  }
  // On this robot some step does rise (the check's overshoot guards): the case is exercised.
  CHECK(std::any_of(guarded.steps.begin(), guarded.steps.end(),
                    [](const StaircaseStep& st) { return !st.accepted_because.empty(); }));
  // The literal pass has no guards: its steps never rise, and say nothing.
  for (const StaircaseStep& st : paper_staircase(20).steps) CHECK(st.accepted_because.empty());
  // The check is the difference: the literal pass ends chattering on the limiter.
  const StaircaseResult literal = paper_staircase(40);
  const Evaluation<double> lit = evaluate(setup.problem, literal.final_gains);
  CHECK(final_cost < lit.cost);
}

TEST_CASE("the staircase's total budget caps its sweeps") {
  const Config cfg = load_tuning_config(test::source_path("experiments/robots/paper.json"));
  const TuningSetup setup = parse_tuning(cfg);
  StaircaseOptions o;
  o.check = &setup.problem;
  o.budget = 30;  // checked between steps: the first step starting past it is not run
  const StaircaseResult r = run_staircase(cfg.scenario, cfg.gains, o);
  long before_last = 0;
  for (std::size_t i = 0; i + 1 < r.steps.size(); ++i) before_last += r.steps[i].evaluations;
  CHECK(before_last < 30);
  CHECK(r.steps.size() < 6);
}

TEST_CASE("staircase: target_to_json writes every target kind by its field table, as before, and reads back") {
  const PolylineTarget poly({{0, 0}, {1, 0}, {1, 0}, {1, 2.5}}, 0.75);  // the repeated point is dropped
  ZigzagSpec zz;
  zz.seed = 7;
  const std::vector<std::pair<Target, std::string>> cases = {
      {StationaryTarget{{1.5, -2}}, R"({"position":[1.5,-2.0],"type":"stationary"})"},
      {LineTarget{{0, 0.5}, 0.5, 0.25}, R"({"heading":0.25,"speed":0.5,"start":[0.0,0.5],"type":"line"})"},
      {CircleTarget{{1, 2}, 3, -0.5, 0.125},
       R"({"center":[1.0,2.0],"phase":0.125,"radius":3.0,"rate":-0.5,"type":"circle"})"},
      {SineTarget{0.5, 1, 2, 0.25, -1, 3},
       R"({"amplitude":1.0,"omega":2.0,"phase":0.25,"type":"sine","x0":-1.0,"x_speed":0.5,"y0":3.0})"},
      {poly, R"({"speed":0.75,"type":"polyline","waypoints":[[0.0,0.0],[1.0,0.0],[1.0,2.5]]})"},
  };
  // The exact text the hand-written writer gave (the journal's header holds it).
  for (const auto& c : cases) {
    const std::string& expected = c.second;
    CAPTURE(expected);
    CHECK(to_json(c.first).dump() == expected);
  }
  // Every kind, a zigzag too (as the polyline it made), parses back to the same target.
  std::vector<Target> all;
  for (const auto& c : cases) all.push_back(c.first);
  all.push_back(PolylineTarget(zigzag_waypoints(zz), zz.speed));
  for (const Target& t : all) {
    const std::string text = to_json(t).dump();
    CAPTURE(text);
    const nlohmann::json doc = {
        {"base", "paper"}, {"deployment", "ideal"}, {"simulation", {{"dt", 0.01}, {"duration", 1.0}}},
        {"target", to_json(t)}};
    const Config cfg = parse_config(resolve_base(doc, "."));
    CHECK(cfg.scenario.target == t);
  }
}

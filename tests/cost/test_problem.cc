// Tuning problems (cost/problem.h): the cost J, its gradient through Jets as
// the tuners see it (Objective, search coordinates log10 of the gains), the
// least-squares residuals, and the finite penalty of a diverged rollout.
//
// Smooth checks run on a short circle scenario where nothing switches: the
// robot starts 0.36 m behind a target moving on a unit circle, peak voltage
// about 3.9 V (the 12 V limiter never acts), the error never drops below
// 0.2 m (the heading gate never acts) and the heading error stays far from
// +-pi (no atan2 wrap). There every metric checked is a smooth function of
// the gains, so Jets and central differences must agree closely.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

#include <ceres/jet.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/scenarios.h"
#include "tests/support/problems.h"
#include "tuner/eval/jet.h"
#include "tuner/search/tuner.h"

using namespace ddtune;
using nlohmann::json;

namespace {

/// The smooth circle scenario, `duration` s at dt 2 ms, with `extra` merged in.
Config circle_config(double duration, json extra = json::object()) {
  json patch = {{"controller", {{"KP_tau", 1.0}, {"KI_tau", 0.5}}}};
  patch.merge_patch(extra);
  return test::smooth_circle_config(duration, patch);
}

using test::one_scenario;

}  // namespace

TEST_CASE("cost: the smooth scenario really is smooth (no limiter, no heading gate)") {
  const Config cfg = circle_config(2.0);
  double min_er = INFINITY, max_abs_ephi = 0;
  rollout_observed(cfg.scenario, cfg.gains, [&](const Sample<double>& s) {
    min_er = std::min(min_er, s.u.err.e_r);
    max_abs_ephi = std::max(max_abs_ephi, std::abs(s.u.err.e_phi));
  });
  const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
  CHECK(m.saturation_fraction == 0.0);
  CHECK(m.peak_voltage < 6.0);
  CHECK(min_er > 10 * cfg.scenario.controller.heading_gate_radius);
  CHECK(max_abs_ephi < 3.0);
  CHECK_FALSE(m.diverged);
}

TEST_CASE("cost: J is the weighted sum of metric / scale, with the scenario weight") {
  const Config cfg = circle_config(2.0);
  const Metrics m = simulate_metrics(cfg.scenario, cfg.gains);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 2.0, 0.5}, {MetricId::kControlEffort, 0.1, 4.0}});
  p.scenarios[0].weight = 3.0;
  // Overshoot is null on a moving target: the term contributes 0.
  p.scenarios[0].terms.push_back({MetricId::kOvershoot, 100.0, 0.01});
  const Evaluation<double> e = evaluate(p, cfg.gains);
  REQUIRE_FALSE(m.overshoot.has_value());
  const double expected = 3.0 * (2.0 / 0.5 * *m.rms_error + 0.1 / 4.0 * m.control_effort);
  CHECK(e.cost == doctest::Approx(expected).epsilon(1e-14));
  REQUIRE(e.scenario_cost.size() == 1);
  CHECK(e.scenario_cost[0] == doctest::Approx(expected / 3.0).epsilon(1e-14));
  CHECK_FALSE(e.diverged);
  // The cost that residuals() reports from its own rollouts is the same J.
  std::vector<double> r;
  double cost_from_residuals = -1;
  residuals(p, cfg.gains, r, &cost_from_residuals);
  CHECK(cost_from_residuals == doctest::Approx(e.cost).epsilon(1e-14));
  CHECK(r.size() == residual_count(p));
}

TEST_CASE("cost: Objective::merit_and_gradient agrees with central differences of Objective::merit") {
  // Search coordinates are log10 of all six gains; step 1e-4 in log10 (0.023 % in
  // the gain). The central-difference truncation error is O(h^2) ~ 1e-8 relative
  // here, so 1e-4 relative to the largest gradient component is a loose bound.
  const Config cfg = circle_config(2.0);
  const SearchSpace space = make_search_space(cfg.gains);
  const std::vector<double> x = space.coordinates(cfg.gains);
  struct Case {
    const char* name;
    std::vector<CostTerm> terms;
    std::vector<Constraint> constraints;
  };
  const std::vector<Case> cases = {
      {"rms_error", {{MetricId::kRmsError, 1, 1}}, {}},
      {"control_effort", {{MetricId::kControlEffort, 1, 1}}, {}},
      {"energy", {{MetricId::kEnergy, 1, 1}}, {}},
      {"rms_heading_error", {{MetricId::kRmsHeadingError, 1, 1}}, {}},
      {"all four, weighted and scaled",
       {{MetricId::kRmsError, 2, 0.5}, {MetricId::kControlEffort, 0.05, 2},
        {MetricId::kEnergy, 0.3, 1}, {MetricId::kRmsHeadingError, 1, 0.1}},
       {}},
      // An active smooth constraint: the merit adds 1e3 g^2 with g = effort / 1 - 1 > 0.
      {"rms_error with a violated control_effort constraint",
       {{MetricId::kRmsError, 1, 1}},
       {{MetricId::kControlEffort, 1.0, -1}}},
  };
  for (const Case& c : cases) {
    SUBCASE(c.name) {
      TuningProblem p = one_scenario(cfg.scenario, c.terms);
      p.constraints = c.constraints;
      Objective obj(p, space);
      std::vector<double> grad(6, NAN);
      const double m0 = obj.merit_and_gradient(x.data(), grad.data());
      CHECK(m0 == doctest::Approx(obj.merit(x.data())).epsilon(1e-12));
      if (!c.constraints.empty()) {
        const Evaluation<double>& e = obj.evaluation_at(x.data());
        REQUIRE(e.constraints.size() == 1);
        CHECK(e.constraints[0] > 0.1);  // really active, so the penalty's gradient is tested
      }
      const double h = 1e-4;
      double gmax = 0;
      for (double g : grad) gmax = std::max(gmax, std::abs(g));
      REQUIRE(gmax > 0);
      for (int j = 0; j < 6; ++j) {
        std::vector<double> xp = x, xm = x;
        xp[static_cast<std::size_t>(j)] += h;
        xm[static_cast<std::size_t>(j)] -= h;
        const double fd = (obj.merit(xp.data()) - obj.merit(xm.data())) / (2 * h);
        INFO("gain " << Gains::kNames[static_cast<std::size_t>(j)] << ": jet " << grad[static_cast<std::size_t>(j)]
                     << ", central difference " << fd);
        CHECK(std::abs(grad[static_cast<std::size_t>(j)] - fd) <= 1e-4 * gmax);
      }
      // Evaluations: 1 + 6 for the gradient, 1 for the merit, 12 for the differences.
      CHECK(obj.evaluations() == 7 + 1 + 12);
    }
  }
}

TEST_CASE("cost: Jet residuals agree with central differences of double residuals") {
  // rms_error gives the tracking residuals; control_effort and energy the
  // penalty residuals sqrt(w m / c) (energy is positive here).
  const Config cfg = circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1},
                                                {MetricId::kEnergy, 1, 2}, {MetricId::kRmsHeadingError, 1, 0.5}});
  p.residual_period = 0.05;
  const SearchSpace space = make_search_space(cfg.gains);
  const std::vector<double> x = space.coordinates(cfg.gains);
  const std::size_t m = residual_count(p);
  // 2 (e_x, e_y) x 41 samples (t = 0, 0.05, ..., 2) + 3 penalty residuals.
  CHECK(m == 2 * 41 + 3);

  Jet6 xj[6];
  for (int j = 0; j < 6; ++j) xj[j] = Jet6(x[static_cast<std::size_t>(j)], j);
  std::vector<Jet6> rj;
  residuals(p, space.gains(xj), rj);
  std::vector<double> r0;
  residuals(p, space.gains(x), r0);
  REQUIRE(rj.size() == m);
  REQUIRE(r0.size() == m);
  for (std::size_t i = 0; i < m; ++i) CHECK(rj[i].a == doctest::Approx(r0[i]).epsilon(1e-12));

  const double h = 1e-4;
  for (int j = 0; j < 6; ++j) {
    std::vector<double> xp = x, xm = x;
    xp[static_cast<std::size_t>(j)] += h;
    xm[static_cast<std::size_t>(j)] -= h;
    std::vector<double> rp, rm;
    residuals(p, space.gains(xp), rp);
    residuals(p, space.gains(xm), rm);
    double col_max = 0;
    for (std::size_t i = 0; i < m; ++i) col_max = std::max(col_max, std::abs(rj[i].v[j]));
    REQUIRE(col_max > 0);
    double worst = 0;
    std::size_t worst_i = 0;
    for (std::size_t i = 0; i < m; ++i) {
      const double fd = (rp[i] - rm[i]) / (2 * h);
      const double err = std::abs(rj[i].v[j] - fd);
      if (err > worst) {
        worst = err;
        worst_i = i;
      }
    }
    INFO("gain " << Gains::kNames[static_cast<std::size_t>(j)] << ": worst residual " << worst_i << ", |jet - fd| "
                 << worst << ", largest |jet| in the column " << col_max);
    CHECK(worst <= 1e-4 * col_max);
  }
}

TEST_CASE("cost: with residual_period = dt the residuals' sum of squares is rms_error^2 plus the final sample") {
  // residuals() samples e_x, e_y at k = k0 .. n (the final state included) with
  // weight sqrt(dt / (T - t0)); rms_error^2 sums e_r^2 dt / (T - t0) over the
  // integrated samples k < n with t_k >= t0. So the two differ exactly by
  // final_error^2 dt / (T - t0), for any metrics.from t0 on the grid.
  for (double t0 : {0.0, 0.1, 0.3, 0.5, 0.7, 1.3}) {
    CAPTURE(t0);
    const Config cfg = circle_config(2.0, {{"metrics", {{"from", t0}}}});
    TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.2, 4}});
    p.residual_period = cfg.scenario.sim.dt;
    const Evaluation<double> e = evaluate(p, cfg.gains);
    std::vector<double> r;
    residuals(p, cfg.gains, r);
    REQUIRE(r.size() == residual_count(p));
    double tracking = 0;
    for (std::size_t i = 0; i + 1 < r.size(); ++i) tracking += r[i] * r[i];
    const double rms = *e.metrics[0].rms_error, fin = *e.metrics[0].final_error;
    CHECK(tracking == doctest::Approx(rms * rms + fin * fin * 0.002 / (2.0 - t0)).epsilon(1e-12));
    // The last residual is the penalty sqrt(w m / c) of the effort term.
    CHECK(r.back() * r.back() == doctest::Approx(0.2 / 4 * e.metrics[0].control_effort).epsilon(1e-12));
  }
}

TEST_CASE("cost: a diverged rollout costs a finite penalty between P and 2P, more the earlier it diverges") {
  // The 12 V limiter bounds the voltage, so with the paper's motor no gains make
  // the quasi-static model diverge (KP_tau = 1e4 at dt = 10 ms merely chatters).
  // Without the limiter (V_max = 1e6 V) a large KP_tau makes RK4 at dt = 10 ms
  // unstable within a few steps.
  {
    const Config limited = test::paper_config({{"simulation", {{"dt", 0.01}, {"duration", 3.0}}}});
    const TuningProblem lp = one_scenario(limited.scenario, {{MetricId::kRmsError, 1, 1}});
    Gains g = limited.gains;
    g.KP_tau = 1e4;
    const Evaluation<double> e = evaluate(lp, g);
    CHECK_FALSE(e.diverged);
    CHECK(std::isfinite(e.cost));
  }
  const Config cfg = test::paper_config({{"simulation", {{"dt", 0.01}, {"duration", 3.0}}}, {"motor", {{"V_max", 1e6}}}});
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 1, 1}});
  p.constraints = {{MetricId::kOvershoot, 0.05, -1}};
  p.divergence_penalty = 100;
  const double P = p.divergence_penalty;
  const long n = cfg.scenario.sim.steps();

  auto gains_with_kp = [&](double kp) {
    Gains g = cfg.gains;
    g.KP_tau = kp;
    return g;
  };
  for (double kp : {1e4, 30.0, 8.0}) {
    CAPTURE(kp);
    const Gains g = gains_with_kp(kp);
    const Evaluation<double> e = evaluate(p, g);
    CHECK(e.diverged);
    REQUIRE(e.status.size() == 1);
    CHECK(e.status[0].diverged);
    CHECK(e.status[0].steps_done < n);
    CHECK(std::isfinite(e.cost));
    CHECK(e.cost > P);
    CHECK(e.cost <= 2 * P);
    const double f = static_cast<double>(e.status[0].steps_done) / static_cast<double>(n);
    CHECK(e.cost == doctest::Approx(P * (2.0 - f)).epsilon(1e-14));
    // A diverged scenario violates every constraint on it by +1.
    REQUIRE(e.constraints.size() == 1);
    CHECK(e.constraints[0] == 1.0);
    // Residuals stay finite; their cost is the same penalty.
    std::vector<double> r;
    double c = -1;
    residuals(p, g, r, &c);
    CHECK(r.size() == residual_count(p));
    CHECK(std::all_of(r.begin(), r.end(), [](double v) { return std::isfinite(v); }));
    CHECK(c == doctest::Approx(e.cost).epsilon(1e-14));
    // What a tuner sees is finite too, gradient included.
    const SearchSpace space = make_search_space(g);
    Objective obj(p, space);
    const std::vector<double> x = space.coordinates(g);
    std::vector<double> grad(6, NAN);
    CHECK(std::isfinite(obj.merit(x.data())));
    CHECK(std::isfinite(obj.merit_and_gradient(x.data(), grad.data())));
    CHECK(std::all_of(grad.begin(), grad.end(), [](double v) { return std::isfinite(v); }));
  }
  // Earlier divergence costs more.
  const Evaluation<double> early = evaluate(p, gains_with_kp(30.0)), late = evaluate(p, gains_with_kp(8.0));
  REQUIRE(early.status[0].steps_done < late.status[0].steps_done);
  CHECK(early.cost > late.cost);
  // The paper's KP_tau with the same settings completes, far below the penalty.
  const Evaluation<double> ok = evaluate(p, gains_with_kp(3.0));
  CHECK_FALSE(ok.diverged);
  CHECK(ok.cost < P);

  SUBCASE("one diverged scenario among two: its weight times the penalty is added") {
    TuningProblem two = p;
    const Config good = circle_config(2.0);
    CostScenario cs;
    cs.name = "circle";
    cs.scenario = good.scenario;
    cs.weight = 0.5;
    cs.terms = {{MetricId::kRmsError, 1, 1}};
    two.scenarios.push_back(cs);
    two.scenarios[0].weight = 2.0;
    const Gains g = gains_with_kp(1e4);
    const Evaluation<double> e = evaluate(two, g);
    CHECK(e.diverged);
    CHECK_FALSE(e.status[1].diverged);
    const double f = static_cast<double>(e.status[0].steps_done) / static_cast<double>(n);
    CHECK(e.cost == doctest::Approx(2.0 * P * (2.0 - f) + 0.5 * *e.metrics[1].rms_error).epsilon(1e-13));
    // The constraint with scenario -1 applies to both; only the diverged one gets +1.
    REQUIRE(e.constraints.size() == 2);
    CHECK(e.constraints[0] == 1.0);
    CHECK(e.constraints[1] == -1.0);  // overshoot is null on the circle: satisfied
  }
}

TEST_CASE("cost: metric names round-trip, and constraint_count counts per scenario") {
  for (const std::string& name : metric_names()) {
    CAPTURE(name);
    const MetricId id = metric_from_name(name);
    CHECK(id != MetricId::kInvalid);
    CHECK(std::string(metric_name(id)) == name);
  }
  CHECK(metric_names().size() == 19);
  CHECK(metric_from_name("nonsense") == MetricId::kInvalid);
  TuningProblem p;
  p.scenarios.resize(3);
  p.constraints = {{MetricId::kOvershoot, 0.1, -1}, {MetricId::kPeakVoltage, 10, 2}};
  CHECK(constraint_count(p) == 4);
}

TEST_CASE("cost: Jet evaluations and residuals of several scenarios are the same bits on 1 and 2 threads") {
  // Three scenarios of different lengths (so different residual counts) and weights.
  TuningProblem p;
  for (int s = 0; s < 3; ++s) {
    const Config cfg = circle_config(1.0 + 0.5 * s, {{"simulation", {{"initial_state", {{"x", 0.8 - 0.2 * s}}}}}});
    TuningProblem one = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}},
                                     "circle" + std::to_string(s));
    one.scenarios[0].weight = 1.0 + s;
    p.scenarios.push_back(one.scenarios[0]);
  }
  p.residual_period = 0.05;
  const Config cfg = circle_config(1.0);
  const SearchSpace space = make_search_space(cfg.gains);
  const std::vector<double> x = space.coordinates(cfg.gains);
  Jet6 xj[6];
  for (int j = 0; j < 6; ++j) xj[j] = Jet6(x[static_cast<std::size_t>(j)], j);
  auto same_jet = [](const Jet6& a, const Jet6& b) {
    bool same = a.a == b.a;
    for (int j = 0; j < 6; ++j) same = same && a.v[j] == b.v[j];
    return same;
  };

  const int saved = omp_get_max_threads();
  std::vector<Evaluation<Jet6>> ev;
  std::vector<std::vector<Jet6>> rj;
  std::vector<std::vector<double>> rd;
  std::vector<double> cost;
  for (int threads : {1, 2}) {
    omp_set_num_threads(threads);
    ev.push_back(evaluate(p, space.gains(xj)));
    rj.emplace_back();
    residuals(p, space.gains(xj), rj.back());
    rd.emplace_back();
    cost.push_back(0);
    residuals(p, space.gains(x), rd.back(), &cost.back());
  }
  omp_set_num_threads(saved);
  CHECK(same_jet(ev[0].cost, ev[1].cost));
  REQUIRE(ev[0].scenario_cost.size() == 3);
  for (std::size_t s = 0; s < 3; ++s) CHECK(same_jet(ev[0].scenario_cost[s], ev[1].scenario_cost[s]));
  REQUIRE(rj[0].size() == residual_count(p));
  REQUIRE(rj[1].size() == rj[0].size());
  for (std::size_t i = 0; i < rj[0].size(); ++i) CHECK(same_jet(rj[0][i], rj[1][i]));
  CHECK(rd[0] == rd[1]);
  CHECK(cost[0] == cost[1]);

  // Each scenario's block is that scenario's residuals alone, in order, and
  // the cost is the scenario costs summed in order: the layout of one thread.
  const Gains g = space.gains(x);  // through log10 and back, as rd was computed
  const Evaluation<double> e = evaluate(p, g);
  CHECK(cost[0] == e.cost);
  CHECK(ev[0].cost.a == e.cost);
  std::vector<double> joined;
  for (const CostScenario& cs : p.scenarios) {
    TuningProblem one;
    one.scenarios.push_back(cs);
    one.residual_period = p.residual_period;
    std::vector<double> r;
    residuals(one, g, r);
    joined.insert(joined.end(), r.begin(), r.end());
  }
  CHECK(joined == rd[0]);
}

// Tuners (tuner/search/tuner.h, tuner/search/compare.h): recovery of a known optimum,
// constraints, every method on a tiny problem, and bit-identical comparisons
// for any thread count.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/scenarios.h"
#include "tests/support/problems.h"
#include "tuner/eval/batch.h"
#include "tuner/search/compare.h"
#include "tuner/search/tuner.h"

using namespace ddtune;
using nlohmann::json;

namespace {

/// A circle of radius 1 m at 0.5 rad/s; the robot starts 0.36 m behind the
/// target, already moving, so the RMS error measures tracking rather than the
/// first approach. Paper gains K1..K4 with integrator_init derivative_consistent.
Config tuners_circle_config(double duration) { return test::smooth_circle_config(duration); }

using test::one_scenario;

using test::gain_index;

struct GridBest {
  double f = INFINITY;
  double x = 0, y = 0;  // search coordinates (log10 of the gains)
  bool interior = false;  // the coarse grid's best is not on the coarse grid's edge
};

/// Dense 21 x 21 grid over [x0, x1] x [y0, y1], then `levels` - 1 zooms onto
/// +-2 cells around the best point (each zoom divides the spacing by 5). The
/// grid points are evaluated with batch_map and reduced in index order.
GridBest grid_minimum(const std::function<double(double, double)>& f, double x0, double x1, double y0, double y1,
                      int levels) {
  const int n = 21;
  GridBest b;
  for (int level = 0; level < levels; ++level) {
    const double hx = (x1 - x0) / (n - 1), hy = (y1 - y0) / (n - 1);
    const std::vector<double> v = batch_map(static_cast<std::size_t>(n * n), [&](std::size_t k) {
      const int i = static_cast<int>(k) / n, j = static_cast<int>(k) % n;
      return f(x0 + i * hx, y0 + j * hy);
    });
    int bi = -1, bj = -1;
    for (int k = 0; k < n * n; ++k) {
      if (v[static_cast<std::size_t>(k)] < b.f) {
        b.f = v[static_cast<std::size_t>(k)];
        b.x = x0 + (k / n) * hx;
        b.y = y0 + (k % n) * hy;
        bi = k / n;
        bj = k % n;
      }
    }
    if (level == 0) b.interior = bi > 0 && bi < n - 1 && bj > 0 && bj < n - 1;
    x0 = b.x - 2 * hx;
    x1 = b.x + 2 * hx;
    y0 = b.y - 2 * hy;
    y1 = b.y + 2 * hy;
  }
  return b;
}

double sum_of_squares(const TuningProblem& p, const Gains& g) {
  std::vector<double> r;
  residuals(p, g, r);
  double s = 0;
  for (double v : r) s += v * v;
  return s;
}

void check_summary_consistent(const TuneSummary& s) {
  CHECK(std::isfinite(s.cost));
  CHECK(std::isfinite(s.merit));
  CHECK(s.merit >= s.cost);
  CHECK(s.evaluations_to_best <= s.evaluations);
  for (std::size_t i = 1; i < s.history.size(); ++i) {
    CHECK(s.history[i].evaluations >= s.history[i - 1].evaluations);
    CHECK(s.history[i].best_merit < s.history[i - 1].best_merit);
  }
  for (int i = 0; i < Gains::kSize; ++i) CHECK(std::isfinite(s.gains[i]));
}

}  // namespace

TEST_CASE("tuner: Ceres and NLopt recover the grid optimum of a two-gain problem from gains 2-3x off") {
  // What is recovered: KP_tau and KI_tau (K1..K4 fixed at the paper's values) on
  // the 4 s circle, cost J = rms_error + 0.05 control_effort. Tracking residuals
  // cannot encode "the gains G*" directly, so the ground truth is a dense grid
  // search (21 x 21 over [0.05, 3] x [0.1, 5], refined four times to a spacing
  // of 1.4e-4 in log10, 0.03 % in the gain). The effort term makes the optimum
  // interior: more KI_tau tracks better but costs effort. Near it the voltage
  // stays below the 12 V limiter, so J is smooth there.
  //
  // Ceres minimises its least-squares model, the sum of squared residuals F
  // (about rms_error^2 + 0.05 control_effort, residual_period = dt), not J, and
  // the two minimisers differ (KP_tau, KI_tau about (0.34, 0.91) for J and
  // (0.52, 0.57) for F), so Ceres is checked against the grid optimum of F.
  const Config cfg = tuners_circle_config(4.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
  p.residual_period = cfg.scenario.sim.dt;
  SearchSpace space = make_search_space(cfg.gains, {gain_index("KP_tau"), gain_index("KI_tau")});
  const std::function<double(double, double)> J = [&](double x, double y) {
    const double c[2] = {x, y};
    return evaluate(p, space.gains(c)).cost;
  };
  const std::function<double(double, double)> F = [&](double x, double y) {
    const double c[2] = {x, y};
    return sum_of_squares(p, space.gains(c));
  };
  const double lx = std::log10(0.05), ux = std::log10(3.0), ly = std::log10(0.1), uy = std::log10(5.0);
  const GridBest gj = grid_minimum(J, lx, ux, ly, uy, 5);
  const GridBest gf = grid_minimum(F, lx, ux, ly, uy, 5);
  const double kp_j = std::pow(10.0, gj.x), ki_j = std::pow(10.0, gj.y);
  const double kp_f = std::pow(10.0, gf.x), ki_f = std::pow(10.0, gf.y);
  INFO("grid optimum of J: KP_tau " << kp_j << ", KI_tau " << ki_j << ", J " << gj.f);
  INFO("grid optimum of F: KP_tau " << kp_f << ", KI_tau " << ki_f << ", F " << gf.f);

  // The optima are interior: not on the coarse grid's edge, far inside the
  // default bounds, and every neighbour 5 % away in each gain costs more.
  REQUIRE(gj.interior);
  REQUIRE(gf.interior);
  for (const GridBest* g : {&gj, &gf}) {
    const double d = std::log10(1.05);
    const bool is_j = g == &gj;
    for (int a = -1; a <= 1; ++a)
      for (int b = -1; b <= 1; ++b)
        if (a != 0 || b != 0) CHECK((is_j ? J : F)(g->x + a * d, g->y + b * d) > g->f);
  }
  {
    Gains at = cfg.gains;
    at.KP_tau = kp_j;
    at.KI_tau = ki_j;
    CHECK(evaluate(p, at).metrics[0].saturation_fraction == 0.0);
    at.KP_tau = kp_f;
    at.KI_tau = ki_f;
    CHECK(evaluate(p, at).metrics[0].saturation_fraction == 0.0);
  }
  // The two optima differ (so Ceres's own truth is needed), by more than the tolerance.
  CHECK(std::abs(kp_f / kp_j - 1) > 0.1);

  // Start 2-3x off: KP_tau 1.0 (3.0x / 1.9x above), KI_tau 0.3 (3.0x / 1.9x below).
  space.start.KP_tau = 1.0;
  space.start.KI_tau = 0.3;
  CHECK(space.start.KP_tau / kp_j > 2.0);
  CHECK(ki_j / space.start.KI_tau > 2.0);
  CHECK(space.start.KP_tau / kp_f > 1.5);
  CHECK(ki_f / space.start.KI_tau > 1.5);

  // (Plain loops, not SUBCASEs: a SUBCASE would rerun the grid search.)
  for (const char* method : {"LN_BOBYQA", "LD_LBFGS"}) {
    CAPTURE(method);
    TunerOptions o;
    o.method = method;
    o.budget = 300;
    const TuneSummary s = tune(p, space, o);
    INFO(method << ": KP_tau " << s.gains.KP_tau << ", KI_tau " << s.gains.KI_tau << ", J " << s.cost << " after "
                << s.evaluations << " evaluations; " << s.details.dump());
    check_summary_consistent(s);
    CHECK(std::abs(s.gains.KP_tau / kp_j - 1) < 0.02);
    CHECK(std::abs(s.gains.KI_tau / ki_j - 1) < 0.02);
    CHECK(std::abs(s.cost - gj.f) <= 1e-6 * gj.f);
    CHECK(s.evaluations <= o.budget + 3);
    for (int i : {0, 1, 2, 3}) CHECK(s.gains[i] == cfg.gains[i]);  // the fixed gains stay fixed
  }
  {
    // Ceres needs about 370 evaluations here (40 Levenberg-Marquardt
    // iterations, each Jacobian charged 1 + 2); the budget leaves room. (With
    // budget 300 it stops about 3 % off, see the report on budget exhaustion.)
    TunerOptions o;
    o.method = "ceres";
    o.budget = 1000;
    const TuneSummary s = tune(p, space, o);
    const double f = sum_of_squares(p, s.gains);
    INFO("ceres: KP_tau " << s.gains.KP_tau << ", KI_tau " << s.gains.KI_tau << ", F " << f << " after "
                          << s.evaluations << " evaluations; " << s.details.dump());
    check_summary_consistent(s);
    CHECK(std::abs(s.gains.KP_tau / kp_f - 1) < 0.02);
    CHECK(std::abs(s.gains.KI_tau / ki_f - 1) < 0.02);
    CHECK(std::abs(f - gf.f) <= 1e-6 * gf.f);
    CHECK(s.details.at("final_least_squares_cost").get<double>() == doctest::Approx(f / 2).epsilon(1e-9));
    CHECK(s.evaluations <= o.budget + 3);
  }
}

TEST_CASE("tuner: constrained methods respect a constraint that is active at the unconstrained optimum") {
  // J = rms_error on the 4 s circle over KP_tau, KI_tau. Unconstrained, the best
  // tracking drives the voltage into the 12 V limiter; peak_voltage <= 8 V
  // forbids that, so the constrained optimum lies on the constraint.
  const Config cfg = tuners_circle_config(4.0);
  TuningProblem constrained = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  constrained.constraints = {{MetricId::kPeakVoltage, 8.0, 0}};
  TuningProblem free_problem = constrained;
  free_problem.constraints.clear();
  SearchSpace space = make_search_space(cfg.gains, {gain_index("KP_tau"), gain_index("KI_tau")});
  space.start.KP_tau = 1.0;
  space.start.KI_tau = 0.3;
  REQUIRE(evaluate(constrained, space.start).constraints.at(0) < 0);  // a feasible start

  TunerOptions o;
  o.budget = 300;
  o.method = "LN_BOBYQA";
  const TuneSummary unconstrained = tune(free_problem, space, o);
  const Evaluation<double> at_free = evaluate(constrained, unconstrained.gains);
  INFO("LN_BOBYQA without the constraint: peak voltage " << at_free.metrics[0].peak_voltage << ", J "
                                                          << unconstrained.cost);
  CHECK(at_free.constraints.at(0) > 0.1);  // violates it clearly: the constraint matters

  for (const char* method : {"LN_COBYLA", "GN_ISRES"}) {
    SUBCASE(method) {
      o.method = method;
      const TuneSummary s = tune(constrained, space, o);
      const Evaluation<double> e = evaluate(constrained, s.gains);
      INFO(method << ": KP_tau " << s.gains.KP_tau << ", KI_tau " << s.gains.KI_tau << ", peak voltage "
                  << e.metrics[0].peak_voltage << ", J " << s.cost << ", max violation " << s.max_violation << ", "
                  << s.evaluations << " evaluations");
      check_summary_consistent(s);
      REQUIRE(e.constraints.size() == 1);
      for (double g : e.constraints) CHECK(g <= 1e-3);
      CHECK(s.max_violation <= 1e-3);
      CHECK(s.max_violation == doctest::Approx(std::max(0.0, e.constraints[0])));
      CHECK(s.evaluations <= o.budget);
      // Better than the feasible start, but not as good as the unconstrained optimum.
      CHECK(s.cost < evaluate(constrained, space.start).cost);
      CHECK(s.cost > unconstrained.cost);
      // COBYLA, a local method, ends on the constraint (within 1 % of 8 V).
      if (std::string(method) == "LN_COBYLA") CHECK(e.metrics[0].peak_voltage > 0.99 * 8.0);
    }
  }
}

TEST_CASE("tuner: every method runs on a tiny problem within its budget") {
  // 2 s circle, three free gains (dim 3), a loose constraint so that the
  // constraint paths run too. A value-and-gradient call is charged 1 + dim, so a
  // gradient method may end at most 1 + dim past the budget.
  const Config cfg = tuners_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  SearchSpace space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau"), gain_index("KI_tau")});
  const long dim = space.dim();
  const double start_merit = [&] {
    Objective obj(p, space);
    const std::vector<double> x = space.coordinates(space.start);
    return obj.merit(x.data());
  }();
  REQUIRE(tuner_methods().size() == 14);
  for (const std::string& method : tuner_methods()) {
    for (long budget : {10L, 25L}) {
      CAPTURE(method);
      CAPTURE(budget);
      TunerOptions o;
      o.method = method;
      o.budget = budget;
      TuneSummary s;
      REQUIRE_NOTHROW(s = tune(p, space, o));
      check_summary_consistent(s);
      CHECK(s.method == method);
      CHECK(s.evaluations >= 1);
      CHECK(s.evaluations <= budget + (1 + dim));
      if (!is_gradient_method(method)) CHECK(s.evaluations <= budget);
      // Local searches evaluate the warm start first, so they never end worse;
      // up to rounding: NLopt's BOBYQA (multistart's local method) rescales the
      // coordinates, so its "start" can be the warm start moved by an ulp
      // (seen: 5.6e-17 above at budget 10).
      const bool local = method.rfind("LN_", 0) == 0 || method.rfind("LD_", 0) == 0 || method == "multistart";
      CAPTURE(s.merit - start_merit);
      if (local) CHECK(s.merit <= start_merit * (1 + 1e-12));
      CHECK(s.cost == doctest::Approx(evaluate(p, s.gains).cost).epsilon(1e-14));
    }
  }
  TunerOptions unknown;
  unknown.method = "LN_NOSUCH";
  CHECK_THROWS_AS(tune(p, space, unknown), std::invalid_argument);
}

TEST_CASE("tuner: GN_CRS2_LM stops at its budget, which NLopt's maxeval alone does not guarantee") {
  // CRS2-LM can follow a failed trial point with a mutation in the same
  // iteration, one evaluation past maxeval (seen: 121 of 120 on this problem);
  // the objective's own count stops it, and the run says MAXEVAL_REACHED, not
  // interrupted.
  const Config cfg = tuners_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  SearchSpace space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau"), gain_index("KI_tau")});
  int at_budget = 0;
  for (long budget = 100; budget <= 124; ++budget) {
    CAPTURE(budget);
    TunerOptions o;
    o.method = "GN_CRS2_LM";
    o.budget = budget;
    o.seed = 5;
    const TuneSummary s = tune(p, space, o);
    CHECK(s.evaluations <= budget);
    CHECK_FALSE(s.interrupted);
    CHECK(s.details.at("nlopt_result") != "interrupted");
    if (s.evaluations == budget) {
      ++at_budget;
      CHECK(s.details.at("nlopt_result") == "MAXEVAL_REACHED");
    }
  }
  CHECK(at_budget > 0);
}

TEST_CASE("tuner: compare_methods gives the same bits with 1 and 2 threads") {
  const Config cfg = tuners_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
  p.constraints = {{MetricId::kPeakVoltage, 10.0, -1}};
  SearchSpace space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau"), gain_index("KI_tau")});
  TunerOptions o;
  o.budget = 120;  // multistart: 2 starts of 60
  o.seed = 5;
  const std::vector<MethodSpec> methods = {optimiser_method("LN_BOBYQA"), optimiser_method("multistart"),
                                           optimiser_method("GN_CRS2_LM")};
  const int saved = omp_get_max_threads();
  omp_set_num_threads(1);
  const std::vector<CompareEntry> one = compare_methods(p, space, o, methods);
  omp_set_num_threads(2);
  const std::vector<CompareEntry> two = compare_methods(p, space, o, methods);
  // tune("multistart") with parallel local searches, too.
  TunerOptions ms = o;
  ms.method = "multistart";
  ms.parallel = true;
  omp_set_num_threads(1);
  const TuneSummary ms1 = tune(p, space, ms);
  omp_set_num_threads(2);
  const TuneSummary ms2 = tune(p, space, ms);
  omp_set_num_threads(saved);

  auto same = [](const TuneSummary& a, const TuneSummary& b) {
    CHECK(a.method == b.method);
    for (int i = 0; i < Gains::kSize; ++i) CHECK(a.gains[i] == b.gains[i]);
    CHECK(a.cost == b.cost);
    CHECK(a.merit == b.merit);
    CHECK(a.max_violation == b.max_violation);
    CHECK(a.evaluations == b.evaluations);
    CHECK(a.evaluations_to_best == b.evaluations_to_best);
    CHECK(a.evaluation.constraints == b.evaluation.constraints);
    REQUIRE(a.history.size() == b.history.size());
    for (std::size_t i = 0; i < a.history.size(); ++i) {
      CHECK(a.history[i].evaluations == b.history[i].evaluations);
      CHECK(a.history[i].best_merit == b.history[i].best_merit);
    }
    CHECK(a.details == b.details);
  };
  REQUIRE(one.size() == 3);
  REQUIRE(two.size() == 3);
  for (std::size_t m = 0; m < one.size(); ++m) {
    CAPTURE(one[m].summary.method);
    CHECK(one[m].summary.method == methods[m].name);
    same(one[m].summary, two[m].summary);
    CHECK(one[m].evaluations_to_within_1pct == two[m].evaluations_to_within_1pct);
    CHECK(one[m].summary.evaluations <= o.budget);
  }
  same(ms1, ms2);
  // The parallel multistart is the serial one run in another order.
  for (int i = 0; i < Gains::kSize; ++i) CHECK(ms1.gains[i] == one[1].summary.gains[i]);
  CHECK(ms1.evaluations == one[1].summary.evaluations);
  // Some method reaches within 1 % of the best merit found; the best one does.
  std::size_t best = 0;
  for (std::size_t m = 0; m < one.size(); ++m)
    if (one[m].summary.merit < one[best].summary.merit) best = m;
  CHECK(one[best].evaluations_to_within_1pct >= 1);
  CHECK(one[best].evaluations_to_within_1pct <= one[best].summary.evaluations);
}

TEST_CASE("tuner: evaluate_fixed reports the exact gains and one evaluation") {
  const Config cfg = tuners_circle_config(2.0);
  TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const TuneSummary s = evaluate_fixed(p, cfg.gains, "paper");
  CHECK(s.method == "paper");
  for (int i = 0; i < Gains::kSize; ++i) CHECK(s.gains[i] == cfg.gains[i]);
  CHECK(s.cost == evaluate(p, cfg.gains).cost);
  CHECK(s.evaluations == 1);
}

TEST_CASE("tuner: a budget below the method's minimum is said, not silent") {
  const Config cfg = tuners_circle_config(2.0);
  const TuningProblem p = one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const SearchSpace space = make_search_space(cfg.gains);
  TunerOptions o;
  o.method = "multistart";
  o.budget = 20;  // two BOBYQA starts need 2 (2 x 6 + 2) = 28
  REQUIRE(minimum_budget("multistart", 6) == 28);
  const TuneSummary s = tune(p, space, o);
  REQUIRE(!s.warnings.empty());
  CHECK(s.warnings.back().find("below the 28 evaluations multistart needs") != std::string::npos);
  o.budget = 28;
  for (const std::string& w : tune(p, space, o).warnings) CHECK(w.find("below the") == std::string::npos);
  // Fewer evaluations than starts: one start per evaluation, never NLopt's
  // maxeval 0 ("no limit").
  for (long starts : {0L, 5L}) {
    CAPTURE(starts);
    o.budget = 1;
    o.starts = starts;
    const TuneSummary tiny = tune(p, space, o);
    CHECK(tiny.evaluations <= 1);
    CHECK(tiny.cost == evaluate(p, tiny.gains).cost);
  }
}

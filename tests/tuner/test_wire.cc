// tuner/mpi/wire.h: what another process decodes runs exactly as the original.
#include <doctest/doctest.h>

#include <cstring>
#include <vector>

#include "cost/problem.h"
#include "cost/robot_problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/problems.h"
#include "tuner/eval/batch.h"
#include "tuner/analysis/sensitivity.h"
#include "tuner/search/tuner.h"
#include "tuner/mpi/wire.h"

using namespace ddtune;

namespace {

template <typename T, typename Put, typename Get>
T round_trip(const T& x, Put put, Get get) {
  wire::Writer w;
  put(w, x);
  const std::vector<char> bytes = w.bytes();
  wire::Reader r(bytes);
  return get(r);
}

// Metrics compared value by value (their padding bytes are not part of them).
void check_same_metrics(const Metrics& a, const Metrics& b) {
  for_each_metric([&](const auto& row) {
    const auto x = row.get(a), y = row.get(b);
    CHECK(metric_as<double>(x).has_value() == metric_as<double>(y).has_value());
    if (metric_as<double>(x) && metric_as<double>(y)) CHECK(*metric_as<double>(x) == *metric_as<double>(y));
  });
  CHECK(a.diverged == b.diverged);
}

}  // namespace

TEST_CASE("wire: every target kind, both motor models and a robust problem run the same bits after a round trip") {
  const Config cfg = test::paper_config({});
  TuningProblem base = robot_relative_problem(cfg.scenario);
  // A polyline (zigzag), a circle, a sine and a line besides the problem's own targets.
  Scenario zz = cfg.scenario;
  zz.target = PolylineTarget(zigzag_waypoints(ZigzagSpec{}), 0.5);
  Scenario circle = cfg.scenario;
  circle.target = CircleTarget{};
  Scenario sine = cfg.scenario;
  sine.target = SineTarget{};
  Scenario line = cfg.scenario;
  line.target = LineTarget{};
  line.motor.inductance = true;
  // Deployed (docs/MODEL.md section 6a): late, noisy, current-limited.
  Deployment dep;
  dep.latency_s = 0.007;
  dep.current_limit = 7;
  dep.seed = 42;
  const Scenario deployed_line = deployed(line, dep);
  const Scenario deployed_circle = deployed(circle, dep);
  for (const Scenario* s : std::initializer_list<const Scenario*>{&zz, &circle, &sine, &line, &deployed_line, &deployed_circle})
    base.scenarios.push_back({"extra", *s, 0.5, base.scenarios[0].terms});
  const TuningProblem robust = robust_problem(base, default_uncertainty(), 3, 7);
  const TuningProblem back = round_trip(robust, wire::put_problem, wire::get_problem);

  REQUIRE(back.scenarios.size() == robust.scenarios.size());
  CHECK(back.sample_of == robust.sample_of);
  CHECK(back.samples == robust.samples);
  CHECK(back.constraints.size() == robust.constraints.size());
  CHECK(back.divergence_penalty == robust.divergence_penalty);
  for (std::size_t s = 0; s < back.scenarios.size(); ++s) {
    CHECK(back.scenarios[s].name == robust.scenarios[s].name);
    CHECK(back.scenarios[s].weight == robust.scenarios[s].weight);
    CHECK(back.scenarios[s].scenario.target.index() == robust.scenarios[s].scenario.target.index());
    CHECK(back.scenarios[s].scenario.deployment == robust.scenarios[s].scenario.deployment);
  }
  const std::vector<Gains> gains = {cfg.gains, Gains{0.05, 4, 8, 0.2, 2, 0.5}};
  const auto a = evaluate_many(EvalContext{}, robust, gains);
  const auto b = evaluate_many(EvalContext{}, back, gains);
  for (std::size_t i = 0; i < gains.size(); ++i) {
    CHECK(a[i].cost == b[i].cost);
    CHECK(a[i].scenario_cost == b[i].scenario_cost);
    CHECK(a[i].constraints == b[i].constraints);
    REQUIRE(a[i].metrics.size() == b[i].metrics.size());
    for (std::size_t s = 0; s < a[i].metrics.size(); ++s) check_same_metrics(a[i].metrics[s], b[i].metrics[s]);
  }
}

TEST_CASE("wire: a tuning summary, its space and the options come back whole") {
  const Config cfg = test::paper_config({{"simulation", {{"duration", 2.0}}}});
  const TuningProblem p = test::one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}});
  const SearchSpace space = make_search_space(cfg.gains, {2, 4});  // K3, KP_tau
  TunerOptions o;
  o.method = "LN_BOBYQA";
  o.budget = 25;
  o.seed = 9;
  o.starts = 3;
  o.race_after = 11;
  o.race_keep = 2;
  const TunerOptions ob = round_trip(o, wire::put_options, wire::get_options);
  CHECK(ob.method == o.method);
  CHECK(ob.budget == o.budget);
  CHECK(ob.seed == o.seed);
  CHECK(ob.starts == o.starts);
  CHECK(ob.race_after == o.race_after);
  CHECK(ob.race_keep == o.race_keep);
  CHECK(ob.xtol_rel == o.xtol_rel);
  CHECK(ob.parallel == o.parallel);
  CHECK(ob.monitor == nullptr);

  TuneSummary t = tune(p, space, o);
  t.warnings = {"first", "second line"};
  t.local_optima = {cfg.gains, t.gains};
  const TuneSummary u = round_trip(t, wire::put_summary, wire::get_summary);
  CHECK(u.method == t.method);
  CHECK(u.gains == t.gains);
  CHECK(u.cost == t.cost);
  CHECK(u.merit == t.merit);
  CHECK(u.evaluations == t.evaluations);
  CHECK(u.evaluations_to_best == t.evaluations_to_best);
  CHECK(u.wall_time_s == t.wall_time_s);
  REQUIRE(u.history.size() == t.history.size());
  for (std::size_t i = 0; i < u.history.size(); ++i) CHECK(u.history[i].best_merit == t.history[i].best_merit);
  CHECK(u.evaluation.cost == t.evaluation.cost);
  CHECK(u.evaluation.scenario_cost == t.evaluation.scenario_cost);
  REQUIRE(u.evaluation.metrics.size() == t.evaluation.metrics.size());
  check_same_metrics(u.evaluation.metrics[0], t.evaluation.metrics[0]);
  CHECK(u.details == t.details);
  CHECK(u.warnings == t.warnings);
  CHECK(u.space.start == t.space.start);
  REQUIRE(u.space.free.size() == t.space.free.size());
  CHECK(u.space.free[1].upper == t.space.free[1].upper);
  CHECK(u.local_optima == t.local_optima);
  CHECK(u.interrupted == t.interrupted);
}

TEST_CASE("wire: truncated bytes are refused, not read past") {
  wire::Writer w;
  wire::put_space(w, SearchSpace{});
  std::vector<char> bytes = w.bytes();
  bytes.pop_back();
  wire::Reader r(bytes);
  CHECK_THROWS_AS(wire::get_space(r), std::runtime_error);
}

// The multi-objective search (tuner/search/pareto.h): dominance, the known front of two
// quadratic objectives, a never-decreasing hypervolume, thread-count-independent
// results, and the robot problem.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>

#include "tests/support/fixtures.h"
#include "tests/support/problems.h"
#include "tuner/search/pareto.h"

using namespace ddtune;

namespace {

// f1 = x^2 + y^2, f2 = (x - 1)^2 + y^2 on [-2, 2]^2: the Pareto set is the
// segment y = 0, 0 <= x <= 1, the front f2 = (1 - sqrt(f1))^2 for f1 in [0, 1].
std::vector<double> two_quadratics(const std::vector<double>& x) {
  return {x[0] * x[0] + x[1] * x[1], (x[0] - 1) * (x[0] - 1) + x[1] * x[1]};
}

ParetoResult quadratic_front(long generations, std::uint64_t seed = 3) {
  ParetoOptions o;
  o.population = 40;
  o.generations = generations;
  o.seed = seed;
  o.reference = {1.5, 1.5};
  return pareto_search(two_quadratics, {-2, -2}, {2, 2}, 2, o);
}

void check_non_dominated(const ParetoResult& r) {
  for (std::size_t i = 0; i < r.front.size(); ++i)
    for (std::size_t j = 0; j < r.front.size(); ++j)
      if (i != j) {
        CHECK_FALSE(dominates(r.front[j].f, r.front[i].f));
        CHECK(r.front[j].f != r.front[i].f);
      }
}

void check_hypervolume_non_decreasing(const ParetoResult& r) {
  REQUIRE(r.history.size() >= 2);
  for (std::size_t g = 1; g < r.history.size(); ++g) CHECK(r.history[g].hypervolume >= r.history[g - 1].hypervolume);
}

}  // namespace

TEST_CASE("pareto: dominance and the non-dominated filter") {
  CHECK(dominates({1, 1}, {1, 2}));
  CHECK_FALSE(dominates({1, 2}, {1, 2}));
  CHECK_FALSE(dominates({0, 3}, {1, 2}));
  const std::vector<std::vector<double>> f = {{1, 3}, {2, 2}, {2, 2}, {3, 3}, {3, 1}, {0.5, 4}};
  CHECK(non_dominated(f) == std::vector<std::size_t>{0, 1, 4, 5});
  // Hypervolume of a staircase by hand, reference (4, 4): slabs of height 1 and widths 3, 2, 1.
  const double hv = hypervolume({{1, 3}, {2, 2}, {3, 1}}, {4, 4});
  CHECK(hv == doctest::Approx(3 * 1 + 2 * 1 + 1 * 1));
  CHECK(hypervolume({{5, 5}}, {4, 4}) == 0.0);
}

TEST_CASE("pareto: knee and weighted point of a known front") {
  // f2 = (1 - sqrt f1)^2 sampled: the knee (closest to the ideal after
  // normalisation, farthest from the line through the ends) is at f1 = f2 = 1/4.
  std::vector<std::vector<double>> front;
  for (int k = 0; k <= 100; ++k) {
    const double x = k / 100.0;
    front.push_back({x * x, (1 - x) * (1 - x)});
  }
  const auto knee = front[knee_point(front)];
  CHECK(knee[0] == doctest::Approx(0.25));
  CHECK(knee[1] == doctest::Approx(0.25));
  CHECK(weighted_point(front, {1, 0}) == 0);  // only f1 counts: its minimum
  CHECK(weighted_point(front, {0, 1}) == 100);
}

TEST_CASE("pareto: NSGA-II finds the known front of two quadratic objectives") {
  const ParetoResult r = quadratic_front(200);
  REQUIRE(r.front.size() >= 40);
  check_non_dominated(r);
  check_hypervolume_non_decreasing(r);
  double lo = 1, hi = 0, worst_gap = 0, worst_y = 0;
  for (const ParetoPoint& p : r.front) {
    CAPTURE(p.x[0]);
    CAPTURE(p.x[1]);
    // No point can lie below the true front f2 = (1 - sqrt f1)^2; the archive's
    // points lie on it or just above (it keeps every point nothing it has seen
    // dominates, early ones included).
    const double f1 = p.f[0];
    const double gap = p.f[1] - (f1 <= 1 ? (1 - std::sqrt(f1)) * (1 - std::sqrt(f1)) : 0.0);
    CHECK(gap >= -1e-12);
    worst_gap = std::max(worst_gap, gap);
    worst_y = std::max(worst_y, std::abs(p.x[1]));
    CHECK(p.x[0] > -0.05);  // between the two minima
    CHECK(p.x[0] < 1.05);
    lo = std::min(lo, f1), hi = std::max(hi, f1);
  }
  MESSAGE("largest gap above the front " << worst_gap << ", largest |y| " << worst_y);
  CHECK(worst_gap < 0.01);
  CHECK(worst_y < 0.05);  // on the segment y = 0
  CHECK(lo < 0.01);  // the front reaches both ends
  CHECK(hi > 0.9);
  // Its hypervolume approaches the exact one: the box [0, 1.5]^2 less the area
  // below the front, the integral of (1 - sqrt f)^2 over [0, 1] = 1/6: 25/12.
  const double exact = 1.5 * 1.5 - 1.0 / 6.0;
  CHECK(r.history.back().hypervolume > 0.99 * exact);
  CHECK(r.history.back().hypervolume <= exact + 1e-12);
  CHECK(r.evaluations == 40 * 201);
}

TEST_CASE("pareto: the same bits for a seed whatever the thread count; another seed differs") {
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  const ParetoResult one = quadratic_front(10);
  omp_set_num_threads(2);
  const ParetoResult two = quadratic_front(10);
  omp_set_num_threads(threads);
  REQUIRE(one.front.size() == two.front.size());
  for (std::size_t i = 0; i < one.front.size(); ++i) {
    CHECK(one.front[i].x == two.front[i].x);
    CHECK(one.front[i].f == two.front[i].f);
  }
  for (std::size_t g = 0; g < one.history.size(); ++g) CHECK(one.history[g].hypervolume == two.history[g].hypervolume);
  const ParetoResult other = quadratic_front(10, 4);
  CHECK(other.front[0].x != one.front[0].x);
}

TEST_CASE("pareto: NSPSO also gives a non-dominated set with a never-decreasing hypervolume") {
  ParetoOptions o;
  o.algorithm = "nspso";
  o.population = 20;
  o.generations = 15;
  const ParetoResult r = pareto_search(two_quadratics, {-2, -2}, {2, 2}, 2, o);
  check_non_dominated(r);
  check_hypervolume_non_decreasing(r);
  CHECK(r.history.back().hypervolume > r.history.front().hypervolume);
}

TEST_CASE("pareto: options pagmo would refuse are refused first") {
  ParetoOptions o;
  o.population = 10;
  CHECK_THROWS_AS(pareto_search(two_quadratics, {-2, -2}, {2, 2}, 2, o), std::invalid_argument);
  o.population = 8;
  CHECK_THROWS_AS(pareto_search(two_quadratics, {-2, -2}, {2, 2}, 1, o), std::invalid_argument);
}

TEST_CASE("pareto: the robot problem's front is non-dominated, objectives as the metrics say") {
  const Config cfg = test::paper_config({{"simulation", {{"dt", 0.005}, {"duration", 2.0}}},
                                         {"target", {{"type", "line"}, {"position", nullptr}, {"start", {0.0, 0.5}}, {"speed", 0.5}}}});
  const TuningProblem p = test::one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}}, "line");
  const SearchSpace s = make_search_space(cfg.gains);
  ParetoOptions o;
  o.population = 16;
  o.generations = 4;
  const ParetoResult r = pareto_search(p, s, o);
  REQUIRE(!r.front.empty());
  check_non_dominated(r);
  check_hypervolume_non_decreasing(r);
  CHECK(r.evaluations == 16 * 5);
  // A front point's objectives are its metrics (one scenario: the mean is the value).
  const ParetoPoint& q = r.front[r.knee];
  const Evaluation<double> e = evaluate(p, s.gains(q.x));
  REQUIRE(!e.diverged);
  CHECK(q.f[0] == e.metrics[0].rms_error);
  CHECK(q.f[1] == e.metrics[0].control_effort);
  CHECK(q.f[2] == e.metrics[0].saturation_fraction);
}

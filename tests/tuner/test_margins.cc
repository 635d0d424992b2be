// Margins of tuned gains on the deployed problem (tuner/analysis/margins.h), and the
// deployed problem's determinism: the same bits for any thread count and in
// batch lanes.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <cstring>

#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tests/support/problems.h"
#include "tests/support/scenarios.h"
#include "tuner/eval/batch.h"
#include "tuner/analysis/margins.h"

using namespace ddtune;

namespace {

TuningSetup deployed_setup(const char* robot) {
  const Config cfg = load_tuning_config(test::source_path(std::string("tests/data/robots/") + robot + ".json"));
  REQUIRE(cfg.deployment_source == "default");
  return parse_tuning(cfg);
}

bool passes_at(const TuningSetup& s, const Gains& g, double latency) {
  const auto q = with_latency(s.problem, latency);
  REQUIRE(q);
  return all_pass(check_requirements(*q, s.requirements, evaluate(*q, g)));
}

}  // namespace

TEST_CASE("margins: the delay margin is monotone: no larger latency passes where a smaller one failed") {
  const TuningSetup s = deployed_setup("tiny6");
  // Gains tuned for this robot at its deployment (tune, auto, seed 1), rounded.
  const Gains g{9.9, 1.8, 10, 0.42, 0.058, 5.1};
  const Margins m = deployment_margins(s.problem, s.requirements, g);
  REQUIRE(m.deployed);
  CHECK(m.latency_s == doctest::Approx(0.005));
  // A direct scan, every millisecond from the deployment's 5 ms up (the margin
  // is about more latency; less need not pass: the gains were tuned at 5 ms).
  long first_fail = -1;
  for (long ms = 5; ms <= 40 && first_fail < 0; ++ms)
    if (!passes_at(s, g, 1e-3 * static_cast<double>(ms))) first_fail = ms;
  REQUIRE(first_fail > 5);  // passes at its own latency
  REQUIRE(m.delay_margin_s);
  // The margin is the last latency before the first failure: none below it fails.
  CHECK(*m.delay_margin_s == doctest::Approx(1e-3 * static_cast<double>(first_fail - 1)));
  REQUIRE(!m.latencies.empty());
  for (std::size_t i = 0; i + 1 < m.latencies.size(); ++i) {
    CHECK(m.latencies[i].second);
    CHECK(m.latencies[i].first < m.latencies[i + 1].first);
  }
  CHECK_FALSE(m.latencies.back().second);
  // The margin requirement's check at twice the latency is that run's own verdict.
  CHECK(m.twice_latency_s == doctest::Approx(0.010));
  CHECK(m.passes_at_twice_latency == passes_at(s, g, 0.010));
  // Rates from the deployment's down, the latency one period: 200 Hz is the tuned one.
  REQUIRE_FALSE(m.rates.empty());
  CHECK(m.rates.front().first == 200);
  CHECK(m.rates.front().second);
  REQUIRE(m.gain_margin_up);
  REQUIRE(m.gain_margin_down);
  CHECK(*m.gain_margin_up >= 1.0);
  CHECK(*m.gain_margin_down <= 1.0);
  CHECK(m.noise_seeds == 8);
}

TEST_CASE("margins: problem variants keep what they must (latency in steps, rate in periods, a stream per scenario)") {
  const TuningSetup s = deployed_setup("small12");
  CHECK_FALSE(with_latency(s.problem, 0.0025));  // not a whole number of 1 ms steps
  const auto q = with_latency(s.problem, 0.012);
  REQUIRE(q);
  for (const CostScenario& cs : q->scenarios) CHECK(cs.scenario.deployment->latency_s == 0.012);
  const auto r = with_rate(s.problem, 50);
  REQUIRE(r);
  for (const CostScenario& cs : r->scenarios) {
    CHECK(cs.scenario.deployment->rate_hz == 50);
    CHECK(cs.scenario.deployment->latency_s == doctest::Approx(0.02));  // still one period late
    CHECK(cs.scenario.controller.period == doctest::Approx(0.02));
    CHECK_FALSE(validate(cs.scenario));
  }
  CHECK_FALSE(with_rate(s.problem, 300));  // 3.33 ms is not a whole number of steps
  // Every scenario of the tuning problem reads its own noise stream.
  for (std::size_t a = 0; a < s.problem.scenarios.size(); ++a)
    for (std::size_t b = a + 1; b < s.problem.scenarios.size(); ++b)
      CHECK(s.problem.scenarios[a].scenario.deployment->seed != s.problem.scenarios[b].scenario.deployment->seed);
  const TuningProblem fresh = with_noise_seeds(s.problem, 77);
  CHECK(fresh.scenarios[0].scenario.deployment->seed == noise_seed(77, 0));
  CHECK(fresh.scenarios[0].scenario.deployment->seed != s.problem.scenarios[0].scenario.deployment->seed);
}

TEST_CASE("the deployed problem gives the same bits on 1 and 2 threads, and in batch lanes") {
  const TuningSetup s = deployed_setup("heavy24");
  std::vector<Gains> gains;
  for (int i = 0; i < 9; ++i) gains.push_back({6.0 + i, 2.0, 10, 0.3 + 0.05 * i, 0.2 + 0.02 * i, 4.0});
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  std::vector<Evaluation<double>> one;
  for (const Gains& g : gains) one.push_back(evaluate(s.problem, g));
  omp_set_num_threads(2);
  const std::vector<Evaluation<double>> many = evaluate_many(EvalContext{}, s.problem, gains);  // lanes where the ISA has them
  std::vector<Evaluation<double>> two;
  for (const Gains& g : gains) two.push_back(evaluate(s.problem, g));
  omp_set_num_threads(threads);
  REQUIRE(many.size() == gains.size());
  for (std::size_t i = 0; i < gains.size(); ++i) {
    CAPTURE(i);
    CHECK(std::memcmp(&one[i].cost, &two[i].cost, sizeof(double)) == 0);
    CHECK(std::memcmp(&one[i].cost, &many[i].cost, sizeof(double)) == 0);
    for (std::size_t k = 0; k < one[i].metrics.size(); ++k) {
      CHECK(std::memcmp(&one[i].metrics[k].chatter, &many[i].metrics[k].chatter, sizeof(double)) == 0);
      CHECK(std::memcmp(&one[i].metrics[k].control_effort, &many[i].metrics[k].control_effort, sizeof(double)) == 0);
    }
  }
}

TEST_CASE("margins: the verdict needs every fresh noise stream and the check at twice the latency") {
  Margins m;
  m.deployed = true;
  m.noise_seeds = 8;
  m.noise_seeds_passing = 8;
  m.passes_at_twice_latency = true;
  CHECK(margins_pass(m));
  m.passes_at_twice_latency = false;  // every stream passes, the doubled latency does not
  CHECK_FALSE(margins_pass(m));
  m.passes_at_twice_latency = true;
  m.noise_seeds_passing = 7;  // the doubled latency passes, one stream does not
  CHECK_FALSE(margins_pass(m));
}

TEST_CASE("step check: dt / 4 keeps the deployment's samples; a resolved run passes, an RK4-unstable step does not") {
  const TuningSetup s = deployed_setup("small12");
  const auto fine = with_step(s.problem, 4);
  REQUIRE(fine);
  for (std::size_t i = 0; i < s.problem.scenarios.size(); ++i) {
    const Scenario& a = s.problem.scenarios[i].scenario;
    const Scenario& b = fine->scenarios[i].scenario;
    CHECK(b.sim.dt == a.sim.dt / 4);
    CHECK(b.sim.steps() == 4 * a.sim.steps());
    CHECK(b.deployment->rate_hz == a.deployment->rate_hz);      // the same controller samples
    CHECK(b.deployment->latency_s == a.deployment->latency_s);  // the same latency in seconds
    CHECK(b.deployment->seed == a.deployment->seed);            // the same noise draws
    CHECK_FALSE(validate(b));
  }
  SUBCASE("the smooth circle at dt = 2 ms: resolved") {
    const Config cfg = test::smooth_circle_config(2.0, {{"controller", {{"KP_tau", 1.0}, {"KI_tau", 0.5}}}});
    const TuningProblem p = test::one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
    const StepCheck c = step_check(p, {}, cfg.gains);
    CHECK(c.dt == 2e-3);
    CHECK(c.fine_dt == 0.5e-3);
    CHECK(c.resolved);
    CHECK(c.moved.empty());
    CHECK(std::abs(c.relative_change) <= 0.005);  // the metrics' first-order quadratures: 0.24 % at 2 ms
    CHECK(describe_step_check(c).find("; resolved") != std::string::npos);
    const nlohmann::ordered_json j = to_json(c);
    CHECK(j.at("resolved") == true);
    CHECK(j.at("fine_dt") == 0.5e-3);
  }
  SUBCASE("the inductive current at one RK4 step of 4 ms (lambda dt = -4.6, beyond RK4's -2.79): not resolved") {
    Config cfg = test::paper_config({{"motor", {{"inductance", true}}},
                                     {"simulation", {{"dt", 0.004}, {"duration", 2.0}, {"substeps", 1}}},
                                     {"deployment", "ideal"}});
    TuningProblem p;
    CostScenario cs;
    cs.name = "coarse";
    cs.scenario = cfg.scenario;
    cs.terms = {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.01, 1}};
    p.scenarios.push_back(cs);
    const StepCheck c = step_check(p, {}, cfg.gains);
    CHECK_FALSE(c.resolved);
    REQUIRE_FALSE(c.moved.empty());
    CHECK(describe_step_check(c).find("NOT RESOLVED") != std::string::npos);
  }
}

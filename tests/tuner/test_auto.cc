// `auto` on robots unlike the paper's (tests/data/robots): the default method,
// budget and robot-relative problem must give gains that meet every default
// requirement, and the gauge must be fixed.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>

#include "experiments/config/tuning_config.h"
#include "experiments/report/reports.h"
#include "experiments/studies/sensitivity_report.h"
#include "tests/support/fixtures.h"
#include "tests/support/problems.h"
#include "tuner/search/auto_tuner.h"
#include "tuner/analysis/sensitivity.h"

using namespace ddtune;

TEST_CASE("auto meets the default requirements on test robots with only robot and motor given (idealised controller)") {
  for (const char* robot : {"heavy24", "small12", "tiny6"}) {
    CAPTURE(robot);
    const Config cfg = with_deployment(
        load_tuning_config(test::source_path(std::string("tests/data/robots/") + robot + ".json")), DeploymentOverride{.ideal = true, .rate_hz = std::nullopt});
    TuningSetup setup = parse_tuning(cfg);
    apply_overrides(setup, {});
    REQUIRE(setup.options.method == "auto");
    REQUIRE(setup.options.budget == 1500);
    const TuneSummary s = tune(setup.problem, setup.space, setup.options);
    const auto req = check_requirements(setup.problem, setup.requirements, s.evaluation);
    MESSAGE(robot << ": cost " << s.cost << " after " << s.evaluations << " evaluations\n"
                  << requirements_table(req));
    CHECK(all_pass(req));
    CHECK(s.evaluations <= setup.options.budget);
    // The gauge: K3 stays at its start value, the other five are searched.
    CHECK(s.gains.K3 == cfg.gains.K3);
    CHECK(s.space.dim() == 5);
    CHECK(s.details.at("identifiability").at("gains").size() == 5);
  }
}

TEST_CASE("auto at the default deployment: no relay, calm voltages, and most requirements met on every test robot") {
  // The deployed problem (200 Hz, one period late, odometry noise) is rugged
  // (docs/TUNING.md, "The deployed problem"): auto meets every requirement on
  // some test robots and seeds, not all. What it must always deliver is a
  // controller that is no relay: the limiter does not reverse, the voltages do
  // not wander, no run diverges, and far more requirements pass than at the
  // start gains.
  int all_met = 0, second_boxes = 0;
  for (const char* robot : {"heavy24", "small12", "tiny6"}) {
    CAPTURE(robot);
    const Config cfg = load_tuning_config(test::source_path(std::string("tests/data/robots/") + robot + ".json"));
    REQUIRE(cfg.scenario.deployment);
    TuningSetup setup = parse_tuning(cfg);
    apply_overrides(setup, {});
    const TuneSummary s = tune(setup.problem, setup.space, setup.options);
    const auto req = check_requirements(setup.problem, setup.requirements, s.evaluation);
    const auto start = check_requirements(setup.problem, setup.requirements, evaluate(setup.problem, setup.space.start));
    MESSAGE(robot << ": cost " << s.cost << " after " << s.evaluations << " evaluations\n" << requirements_table(req));
    long passed = 0, passed_start = 0, fails = 0;
    for (const RequirementResult& r : req) {
      passed += r.pass;
      if (r.metric == "chatter" || r.metric == "diverged") CHECK(r.pass);
      if (r.metric == "voltage_variation") CHECK(*r.value <= 1.5 * r.limit);  // within 50 % of the limit
      fails += !r.pass;
    }
    for (const RequirementResult& r : start) passed_start += r.pass;
    CHECK(fails <= 6);  // of 34; measured on seeds 1-2: 0-6 (docs/TUNING.md)
    // The deployed problem's second multistart searches within a factor 3 of
    // the first one's best point, clipped to the whole box (docs/TUNING.md).
    REQUIRE(s.details.contains("global"));
    if (s.details.contains("global_local_box")) {
      const nlohmann::json& second = s.details.at("global_local_box");
      CHECK(second.at("box_factor") == 3.0);
      CHECK(second.at("box").size() == 5);  // the gauge holds K3
      for (const nlohmann::json& b : second.at("box")) {
        const double c = b.at("center");
        CAPTURE(b.dump());
        CHECK(b.at("lower").get<double>() == std::max(b.at("search_lower").get<double>(), c / 3.0));
        CHECK(b.at("upper").get<double>() == std::min(b.at("search_upper").get<double>(), c * 3.0));
        CHECK(b.at("lower").get<double>() <= c);
        CHECK(c <= b.at("upper").get<double>());
      }
      ++second_boxes;
    }
    CHECK(passed > passed_start);
    all_met += fails == 0;
    CHECK(s.evaluations <= setup.options.budget);
  }
  CHECK(all_met >= 1);
  CHECK(second_boxes == 3);  // each robot's default budget leaves enough for the second multistart
}

TEST_CASE("auto: the controller's symmetry K1, K3 x c, KP_tau, KI_tau / c leaves the cost unchanged") {
  const Config cfg = load_tuning_config(test::source_path("tests/data/robots/small12.json"));
  const TuningSetup setup = parse_tuning(cfg);
  Gains g{2.0, 5.0, 0.7, 0.2, 15.0, 0.3};
  Gains h = g;
  const double c = 8.0;  // a power of two: the products are exact
  h.K1 *= c;
  h.K3 *= c;
  h.KP_tau /= c;
  h.KI_tau /= c;
  const Evaluation<double> a = evaluate(setup.problem, g), b = evaluate(setup.problem, h);
  CHECK(b.cost == doctest::Approx(a.cost).epsilon(1e-9));
  // Hence auto holds K3 and leaves five gains free, in bounds around the robot's own scales.
  nlohmann::json d;
  const SearchSpace s = auto_space(setup.problem, setup.space, &d);
  CHECK(s.dim() == 5);
  for (const FreeGain& f : s.free) {
    CHECK(f.index != 2);
    CHECK(s.start[f.index] >= f.lower);
    CHECK(s.start[f.index] <= f.upper);
  }
  // The default deployment's seed: KP_tau 0.08 times SIMC's speed-loop design (docs/TUNING.md).
  REQUIRE(setup.problem.scenarios.front().scenario.deployment);
  CHECK(s.start.KP_tau == doctest::Approx(0.08 * d.at("simc").at("KP_tau").get<double>()).epsilon(1e-15));
}

TEST_CASE("a gain at its search bound is reported with a suggestion") {
  SearchSpace s = make_search_space(Gains{1e-3, 50, 10, 0.1, 3, 0.7});
  const auto w = bound_warnings(s, s.start);  // K1 at 1e-3 is the lower bound of [1e-3, 10]
  REQUIRE(w.size() == 1);
  CHECK(w[0].find("K1 = 0.001 is at its lower search bound") == 0);
  CHECK(w[0].find("\"K1\": [0.0001, 10]") != std::string::npos);
}

namespace {

template <typename Body>
auto on_threads(int threads, const Body& body) {
  const int before = omp_get_max_threads();
  omp_set_num_threads(threads);
  auto r = body();
  omp_set_num_threads(before);
  return r;
}

// cart12 (inductive motors) with its robot-relative problem cut to 3 s a scenario.
TuningSetup short_inductive_setup() {
  const Config cfg = load_tuning_config(test::source_path("tests/data/robots/cart12.json"));
  TuningSetup setup = parse_tuning(cfg);
  apply_overrides(setup, {});
  for (CostScenario& cs : setup.problem.scenarios) cs.scenario.sim.duration = 3.0;
  setup.options.budget = 200;
  return setup;
}

}  // namespace

TEST_CASE("multi-fidelity auto with inductive motors: searches the quasi-static model, answers on the true one") {
  const TuningSetup setup = short_inductive_setup();
  REQUIRE(setup.problem.scenarios.front().scenario.motor.inductance);
  nlohmann::json qd;
  const auto qs = quasi_static_surrogate(setup.problem, &qd);
  REQUIRE(qs);
  for (const CostScenario& cs : qs->scenarios) CHECK_FALSE(cs.scenario.motor.inductance);
  CHECK(qd.at("tau_e").get<double>() == doctest::Approx(0.001));  // L_a / R_a = 2 mH / 2 ohm
  CHECK(qd.at("tau_e_over_tau_m").get<double>() < 0.1);
  // A quasi-static problem has no surrogate.
  CHECK_FALSE(quasi_static_surrogate(*qs));

  const TuneSummary s =
      on_threads(2, [&] { return run_auto_multifidelity(setup.problem, setup.space, setup.options); });
  const nlohmann::json& ev = s.details.at("evaluations");
  const long cheap = ev.at("quasi_static").get<long>(), dear = ev.at("true_model").get<long>();
  CHECK(cheap > 0);
  CHECK(dear > 0);
  CHECK(cheap + dear == s.evaluations);
  CHECK(s.evaluations <= setup.options.budget);
  CHECK(dear <= 20);  // a tenth of the budget, at least what refine needs (8 candidates + 2 n + 2)
  // Every reported number is the inductive model's, not the surrogate's.
  const Evaluation<double> truth = evaluate(setup.problem, s.gains);
  CHECK(s.cost == truth.cost);
  CHECK(s.evaluation.cost == truth.cost);
  CHECK(s.evaluation.scenario_cost == truth.scenario_cost);
  CHECK(s.evaluation.constraints == truth.constraints);
  CHECK(evaluate(*qs, s.gains).cost != truth.cost);
  // The refined answer is no worse on the true model than the surrogate's own optimum.
  const nlohmann::json& cand = s.details.at("refine").at("candidate_results");
  REQUIRE(cand.size() >= 1);
  const nlohmann::json& b = cand.at(s.details.at("refine").at("best_candidate").get<std::size_t>());
  CHECK_FALSE(better_point(b.at("merit").get<double>(), b.at("max_constraint_violation").get<double>(), s.merit,
                           s.max_violation));
  CHECK(s.details.at("identifiability").at("gains").size() == 5);
  // Deterministic for any thread count.
  const TuneSummary one =
      on_threads(1, [&] { return run_auto_multifidelity(setup.problem, setup.space, setup.options); });
  CHECK(one.gains == s.gains);
  CHECK(one.cost == s.cost);
  CHECK(one.evaluations == s.evaluations);
}

TEST_CASE("warm-started robust auto: from the nominal local optima, a smaller budget on the samples") {
  const Config cfg = load_tuning_config(test::source_path("tests/data/robots/small12.json"));
  TuningSetup setup = parse_tuning(cfg);
  apply_overrides(setup, {});
  for (CostScenario& cs : setup.problem.scenarios) cs.scenario.sim.duration = 3.0;
  setup.options.budget = 300;
  const SensitivityOptions so = parse_sensitivity(cfg, setup.problem);
  const TuningProblem rp = robust_problem(setup.problem, so.uncertain, 4, 7, RobustObjective{});
  TuneSummary nominal;
  const TuneSummary s =
      on_threads(2, [&] { return run_auto_robust(setup.problem, rp, setup.space, setup.options, &nominal); });
  // The nominal search is a plain auto run.
  const TuneSummary plain = tune(setup.problem, setup.space, setup.options);
  CHECK(nominal.gains == plain.gains);
  CHECK(nominal.cost == plain.cost);
  REQUIRE(nominal.local_optima.size() >= 2);
  CHECK(nominal.local_optima.front() == nominal.gains);
  // The robust search: candidates from the nominal run, then a polish, within its budget.
  const long budget = robust_refine_budget(setup.options.budget, nominal.space.dim());
  CHECK(budget == 60);
  CHECK(s.details.at("evaluations").at("robust").get<long>() == s.evaluations);
  CHECK(s.evaluations <= budget);
  CHECK(s.details.at("refine").at("candidates").get<long>() >= 2);
  CHECK(s.details.at("refine").at("candidates").get<long>() <= kRefineCandidates);
  const Evaluation<double> truth = evaluate(rp, s.gains);
  CHECK(s.cost == truth.cost);
  // No worse on the samples than the nominal optimum it started from.
  const Evaluation<double> at_nominal = evaluate(rp, nominal.gains);
  CHECK(s.merit <= Objective(rp, s.space).merit_of(at_nominal));
  CHECK(s.gains.K3 == nominal.gains.K3);  // the nominal run's gauge and space
  const TuneSummary one = on_threads(1, [&] { return run_auto_robust(setup.problem, rp, setup.space, setup.options); });
  CHECK(one.gains == s.gains);
  CHECK(one.cost == s.cost);
}

TEST_CASE("auto: its racing, polish and gauge settings are the documented ones (tuner/search/auto_tuner.h)") {
  // A quick problem, with a budget large enough for more starts than the race keeps.
  Config cfg = test::paper_config({{"simulation", {{"dt", 0.0025}, {"duration", 2.0}}},
                                   {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}}});
  TuningProblem p = test::one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.01, 1}});
  SearchSpace space = make_search_space(cfg.gains, {0, 1, 2, 3, 4, 5});
  TunerOptions o;
  o.method = "auto";
  o.budget = 600;
  o.seed = 3;
  const TuneSummary s = tune(p, space, o);
  const nlohmann::json& d = s.details;
  REQUIRE(d.contains("global"));
  const nlohmann::json& global = d.at("global");
  // 70 % of the budget to the global multistart, 40 evaluations a start, at least 2 and at most 64 starts.
  const long global_budget = o.budget * 7 / 10;
  CHECK(global.at("budget") == global_budget);
  CHECK(global.at("evaluations").get<long>() <= global_budget);
  const long starts = std::clamp(global_budget / 40, 2L, 64L);
  CHECK(global.at("details").at("starts") == starts);
  CHECK(global.at("details").at("evaluations_per_start") == global_budget / starts);
  CHECK(global.at("details").at("local") == "LN_BOBYQA");
  // The race: after BOBYQA's initial design plus two model steps (2 dim + 3), the 8 best starts go on.
  REQUIRE(starts > 8);
  CHECK(s.space.dim() == 5);  // the gauge: K3 held, five gains searched
  CHECK(s.gains.K3 == cfg.gains.K3);
  CHECK(global.at("details").at("race").at("after") == 2 * 5 + 3);
  CHECK(global.at("details").at("race").at("kept").size() == 8);
  // The polish: LN_BOBYQA from the best point with the rest, first steps 0.02 decades, xtol 1e-5.
  REQUIRE(d.contains("polish"));
  CHECK(d.at("polish").at("method") == "LN_BOBYQA");
  CHECK(d.at("polish").at("xtol_rel") == 1e-5);
  CHECK(d.at("polish").at("initial_step_decades") == 0.02);
  CHECK(s.evaluations <= o.budget);
  CHECK(s.evaluations == global.at("evaluations").get<long>() + d.at("polish").at("evaluations").get<long>());
  CHECK(d.at("gauge").get<std::string>().rfind("K3 held at", 0) == 0);
}

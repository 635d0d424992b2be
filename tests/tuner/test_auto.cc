// `auto` on robots unlike the paper's (tests/data/robots): the default method,
// budget and robot-relative problem must give gains that meet every default
// requirement, and the gauge must be fixed.
#include <doctest/doctest.h>

#include "experiments/reports.h"
#include "experiments/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tuner/auto_tuner.h"

using namespace ddtune;

TEST_CASE("auto meets the default requirements on test robots with only robot and motor given") {
  for (const char* robot : {"heavy24", "small12", "tiny6"}) {
    CAPTURE(robot);
    const Config cfg = load_tuning_config(test::source_path(std::string("tests/data/robots/") + robot + ".json"));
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
  CHECK(d.at("simc").at("KP_tau").get<double>() == s.start.KP_tau);
}

TEST_CASE("a gain at its search bound is reported with a suggestion") {
  SearchSpace s = make_search_space(Gains{1e-3, 50, 10, 0.1, 3, 0.7});
  const auto w = bound_warnings(s, s.start);  // K1 at 1e-3 is the lower bound of [1e-3, 10]
  REQUIRE(w.size() == 1);
  CHECK(w[0].find("K1 = 0.001 is at its lower search bound") == 0);
  CHECK(w[0].find("\"K1\": [0.0001, 10]") != std::string::npos);
}

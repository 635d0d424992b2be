// The method registry (tuner_registry), TunerOptions::IsValid, the summary's
// reports and the iteration callback: watching a search changes no bit, and a
// callback that says stop ends it with the best point so far.
#include <doctest/doctest.h>

#include <string>

#include "cost/problem.h"
#include "tests/support/fixtures.h"
#include "tests/support/problems.h"
#include "tuner/search/tuner.h"

using namespace ddtune;

namespace {

using test::one_scenario;

using test::gain_index;

TuningProblem small_problem(SearchSpace& space) {
  const Config cfg = test::paper_config(
      {{"simulation", {{"dt", 0.002}, {"duration", 2.0}, {"initial_state", {{"x", 0.8}, {"y", -0.3}, {"phi", 1.2}, {"v", 0.3}}}}},
       {"target",
        {{"type", "circle"}, {"position", nullptr}, {"center", {0.0, 0.0}}, {"radius", 1.0}, {"rate", 0.5},
         {"phase", 0.0}}}});
  space = make_search_space(cfg.gains, {gain_index("K3"), gain_index("KP_tau"), gain_index("KI_tau")});
  return one_scenario(cfg.scenario, {{MetricId::kRmsError, 1, 1}, {MetricId::kControlEffort, 0.05, 1}});
}

struct StopAfter final : IterationCallback {
  long limit;
  long calls = 0;
  explicit StopAfter(long n) : limit(n) {}
  CallbackReturn operator()(const IterationSummary& s) override {
    ++calls;
    CHECK(s.evaluations >= calls);  // evaluations only grow; a gradient call counts 1 + dim
    return s.evaluations >= limit ? CallbackReturn::kStop : CallbackReturn::kContinue;
  }
};

}  // namespace

TEST_CASE("registry: one entry per method with consistent fields; tuner_methods() is its names") {
  const auto& r = tuner_registry();
  REQUIRE(r.size() == tuner_methods().size());
  for (std::size_t i = 0; i < r.size(); ++i) {
    CAPTURE(r[i].name);
    CHECK(tuner_methods()[i] == r[i].name);
    CHECK(find_tuner_method(r[i].name) == &r[i]);
    CHECK(static_cast<bool>(r[i].run));
    CHECK(r[i].minimum_budget(6) >= 2);
    CHECK(r[i].minimum_budget(6) <= r[i].default_budget);
    CHECK(std::string(r[i].description).size() > 5);
    CHECK(is_gradient_method(r[i].name) == r[i].needs_gradients);
    CHECK(default_budget(r[i].name) == r[i].default_budget);
  }
  CHECK(find_tuner_method("LN_NOSUCH") == nullptr);
  CHECK(find_tuner_method("LD_SLSQP")->handles_constraints);
  // Only COBYLA, ISRES, SLSQP and MMA pass the constraints to the algorithm; the
  // others (auto and multistart among them: BOBYQA inside) penalise them.
  for (const TunerMethod& m : r) {
    CAPTURE(m.name);
    const std::string n = m.name;
    CHECK(m.handles_constraints == (n == "LN_COBYLA" || n == "GN_ISRES" || n == "LD_SLSQP" || n == "LD_MMA"));
  }
  CHECK(find_tuner_method("ceres")->kind == TunerMethod::Kind::kLeastSquares);
  CHECK(minimum_budget("multistart", 6) == 28);
  CHECK(minimum_budget("auto", 6) == 112);
  CHECK(default_budget("auto") == 1500);
}

TEST_CASE("registry: TunerOptions::IsValid names the wrong option") {
  std::string e;
  TunerOptions o;
  CHECK(o.IsValid(&e));
  CHECK(o.IsValid(nullptr));
  o.method = "LN_NOSUCH";
  CHECK_FALSE(o.IsValid(&e));
  CHECK(e.find("unknown method \"LN_NOSUCH\"") == 0);
  o = TunerOptions{};
  o.budget = 0;
  CHECK_FALSE(o.IsValid(&e));
  CHECK(e.find("budget") == 0);
  o = TunerOptions{};
  o.xtol_rel = -1;
  CHECK_FALSE(o.IsValid(&e));
  CHECK(e.find("xtol_rel") == 0);
  o = TunerOptions{};
  o.starts = -1;
  CHECK_FALSE(o.IsValid(&e));
  CHECK(e.find("starts") == 0);
  for (int which : {0, 1}) {
    o = TunerOptions{};
    (which ? o.race_keep : o.race_after) = -1;
    CHECK_FALSE(o.IsValid(&e));
    CHECK(e.find("race_after and race_keep") == 0);
  }
}

TEST_CASE("registry: a monitor changes no bit; a stopping callback ends each method with the best point so far") {
  SearchSpace space;
  const TuningProblem p = small_problem(space);
  for (const char* method : {"LN_BOBYQA", "LD_SLSQP", "multistart", "ceres", "GN_CRS2_LM"}) {
    CAPTURE(method);
    TunerOptions o;
    o.method = method;
    o.budget = 60;
    o.parallel = false;
    const TuneSummary plain = tune(p, space, o);
    CHECK_FALSE(plain.interrupted);

    SearchMonitor watch;
    Progress quiet("test", o.budget, nullptr);
    watch.add(&quiet);
    o.monitor = &watch;
    const TuneSummary watched = tune(p, space, o);
    CHECK_FALSE(watched.interrupted);
    CHECK(watched.evaluations == plain.evaluations);
    for (int i = 0; i < Gains::kSize; ++i) CHECK(watched.gains[i] == plain.gains[i]);
    CHECK(watched.cost == plain.cost);
    CHECK(watch.summary().evaluations == plain.evaluations);

    SearchMonitor stopper;
    StopAfter stop(12);
    stopper.add(&stop);
    o.monitor = &stopper;
    const TuneSummary cut = tune(p, space, o);
    CHECK(cut.interrupted);
    CHECK(cut.evaluations >= 1);
    CHECK(cut.evaluations <= 12 + 1 + space.dim());
    CHECK(cut.evaluations < plain.evaluations);
    // The best point evaluated so far: its cost is that of its gains.
    CHECK(cut.cost == doctest::Approx(evaluate(p, cut.gains).cost).epsilon(1e-14));
    CHECK(cut.BriefReport().find("INTERRUPTED") != std::string::npos);
  }
}

TEST_CASE("registry: BriefReport is one line, FullReport names the method, the gains and the best") {
  SearchSpace space;
  const TuningProblem p = small_problem(space);
  TunerOptions o;
  o.budget = 30;
  const TuneSummary s = tune(p, space, o);
  const std::string b = s.BriefReport();
  CHECK(b.find('\n') == std::string::npos);
  CHECK(b.rfind("LN_BOBYQA: cost ", 0) == 0);
  CHECK(b.find("30 evaluations") != std::string::npos);
  const std::string f = s.FullReport();
  CHECK(f.rfind(b + "\n", 0) == 0);
  CHECK(f.find("quadratic trust-region model (local") != std::string::npos);
  CHECK(f.find("gains: K1 ") != std::string::npos);
  CHECK(f.find("best found after ") != std::string::npos);
}

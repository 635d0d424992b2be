// `tune` at a step that resolves its answer (issue 25, item 1): when the tuned
// run moves at dt / 4 (the step check), the search runs again from the tuned
// gains at dt / 4, and tuned_config.json carries the step used, so that every
// later command sees the problem the answer was tuned and judged on.
// The case: the paper's inductive motor with one RK4 step of 4 ms per dt
// (lambda dt = -4.6, beyond RK4's stability limit of -2.79) and the idealised
// continuous controller, so the search at 4 ms optimises a numerically wrong model.
#include <doctest/doctest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "cost/problem.h"
#include "experiments/config/tuning_config.h"
#include "tuner/search/tuner.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"
#include "tests/support/schema.h"

using namespace ddtune;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

constexpr const char* kCoarseScenario = R"({"base": "paper", "motor": {"inductance": true}, "deployment": "ideal",
  "tuning": {"scenarios": [{"name": "coarse", "simulation": {"dt": 0.004, "duration": 2.0, "substeps": 1},
    "target": {"type": "stationary", "position": [1.0, 0.5]}, "terms": {"rms_error": 1, "control_effort": 0.01}}]}})";

Gains gains_of(const json& j) {
  Gains g;
  for (int i = 0; i < Gains::kSize; ++i) g[i] = j.at(Gains::kNames[static_cast<std::size_t>(i)]).get<double>();
  return g;
}

/// The cost of tuning.json's gains on tuned_config.json's problem.
double cost_on_tuned_config(const fs::path& out) {
  const Config cfg = load_tuning_config((out / "tuned_config.json").string());
  const TuningSetup setup = parse_tuning(cfg);
  return evaluate(setup.problem, gains_of(json::parse(test::slurp(out / "tuning.json")).at("gains"))).cost;
}

}  // namespace

TEST_CASE("step refinement: an unresolved tune is tuned again at dt / 4, and its files carry the step used") {
  test::TempDir tmp("step_refine");
  const fs::path cfg = tmp.write("c.json", kCoarseScenario);
  const std::string args = " --budget 150 --no-plots --quiet --out ";

  const test::RunResult r = test::run_ddtune(tmp, "tune " + test::quoted(cfg) + args + test::quoted(tmp.path / "a"));
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.find("tune: the tuned run is not resolved at dt 4 ms") != std::string::npos);
  CHECK(r.err.find("tuning again at dt 1 ms from these gains") != std::string::npos);
  CHECK(r.err.find("tune: step used: dt 1 ms (1 refinement)") != std::string::npos);
  const json t = json::parse(test::slurp(tmp.path / "a" / "tuning.json"));
  const test::SchemaValidator schema(json::parse(test::slurp(fs::path(DDTUNE_SOURCE_DIR) / "docs" / "tuning.schema.json")),
                                     true);  // and every key written is listed
  const std::vector<std::string> errors = schema.validate(t);
  INFO(test::joined_errors(errors));
  CHECK(errors.empty());
  REQUIRE(t.at("step_refinements").size() == 1);
  const json& first = t.at("step_refinements")[0];
  CHECK(first.at("dt") == 0.004);
  CHECK_FALSE(first.at("moved").empty());
  CHECK(t.at("step_check").at("dt") == 0.001);
  CHECK(t.at("step_check").at("resolved") == true);
  // The coarse search's cost is the wrong model's; the refined one is far below it.
  CHECK(t.at("cost").get<double>() < 0.1 * first.at("cost").get<double>());
  CHECK(t.at("evaluations").get<long>() > first.at("evaluations").get<long>());  // both searches counted
  const json tc = json::parse(test::slurp(tmp.path / "a" / "tuned_config.json"));
  CHECK(tc.at("tuning").at("scenarios")[0].at("simulation").at("dt") == 0.001);
  CHECK(tc.at("tuning").at("scenarios")[0].at("simulation").at("substeps") == 1);  // the rest as configured
  CHECK(cost_on_tuned_config(tmp.path / "a") == t.at("cost").get<double>());
  {  // Refining never loses: the gains it started from are no better at the finer step.
    const TuningSetup fine = parse_tuning(load_tuning_config((tmp.path / "a" / "tuned_config.json").string()));
    Objective obj(fine.problem, fine.space);
    const std::vector<double> x = fine.space.coordinates(gains_of(first.at("gains")));
    obj.merit(x.data());
    const TuneSummary before = obj.summary("");
    CHECK_FALSE(better_point(before.merit, before.max_violation, t.at("merit").get<double>(),
                             t.at("max_constraint_violation").get<double>()));
  }

  // --fixed-step: the old behaviour, judged only.
  const test::RunResult f =
      test::run_ddtune(tmp, "tune " + test::quoted(cfg) + args + test::quoted(tmp.path / "b") + " --fixed-step");
  INFO("stderr (--fixed-step): " << f.err);
  REQUIRE(f.status == 0);
  CHECK(f.err.find("tuning again") == std::string::npos);
  const json tf = json::parse(test::slurp(tmp.path / "b" / "tuning.json"));
  CHECK_FALSE(tf.contains("step_refinements"));
  CHECK(tf.at("step_check").at("resolved") == false);
  CHECK(tf.at("verdict").at("text").get<std::string>().find("not resolved by the integration step") != std::string::npos);
  CHECK(json::parse(test::slurp(tmp.path / "b" / "tuned_config.json")).at("tuning").at("scenarios")[0].at("simulation").at("dt") == 0.004);
  CHECK(cost_on_tuned_config(tmp.path / "b") == tf.at("cost").get<double>());
}

TEST_CASE("step refinement: the default problem's step is the config's simulation.dt") {
  test::TempDir tmp("step_refine_default");
  const fs::path cfg = tmp.write(
      "c.json", R"({"base": "paper", "motor": {"inductance": true}, "deployment": "ideal", "simulation": {"dt": 0.004, "substeps": 1}})");
  const test::RunResult r =
      test::run_ddtune(tmp, "tune " + test::quoted(cfg) + " --budget 120 --no-plots --quiet --out " + test::quoted(tmp.path / "a"));
  INFO("stderr: " << r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.find("tune: step used: dt 1 ms") != std::string::npos);
  const json t = json::parse(test::slurp(tmp.path / "a" / "tuning.json"));
  CHECK(t.at("step_refinements").size() == 1);
  CHECK(t.at("step_check").at("resolved") == true);
  const json tc = json::parse(test::slurp(tmp.path / "a" / "tuned_config.json"));
  CHECK(tc.at("simulation").at("dt") == 0.001);
  // The default problem: still derived from the robot, now at 1 ms.
  CHECK_FALSE((tc.contains("tuning") && tc.at("tuning").contains("scenarios")));
  CHECK(cost_on_tuned_config(tmp.path / "a") == t.at("cost").get<double>());
}

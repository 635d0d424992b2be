// The `tuning` section (experiments/config/tuning_config.h): what parse_tuning reads,
// every bad input rejected with the JSON pointer of the field, and the `tune`
// and `compare` commands run as a user would (DDTUNE_EXE).
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <sys/wait.h>
#include <unistd.h>
#include <vector>

#include "experiments/config/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"

using namespace ddtune;
using nlohmann::json;

namespace {

namespace fs = std::filesystem;

/// A small valid tuning section: one circle scenario, a constraint on it, two
/// free gains, one bound.
json good_tuning() {
  return json::parse(R"({
    "scenarios": [{
      "name": "circle",
      "weight": 2,
      "simulation": {"dt": 0.0025, "duration": 2,
                     "initial_state": {"x": 0.8, "y": -0.3, "phi": 1.2, "v": 0.3}},
      "target": {"type": "circle", "center": [0, 0], "radius": 1, "rate": 0.5},
      "terms": {"rms_error": 1, "control_effort": {"weight": 0.05, "scale": 2}}
    }],
    "constraints": [{"metric": "peak_voltage", "max": 10, "scenario": "circle"}],
    "free": ["KP_tau", "KI_tau"],
    "bounds": {"KP_tau": [0.01, 100]},
    "method": "LN_BOBYQA",
    "budget": 50,
    "seed": 3
  })");
}

TuningSetup parse_section(const json& tuning) { return parse_tuning(test::paper_config({{"tuning", tuning}})); }

/// parse_tuning must throw a ConfigError at exactly `where`.
void expect_error(const json& tuning, const std::string& where) {
  INFO("tuning section: " << tuning.dump());
  bool thrown = false;
  try {
    (void)parse_section(tuning);
  } catch (const ConfigError& e) {
    thrown = true;
    const std::string what = e.what();
    INFO("error: " << what);
    CHECK(e.where() == where);
    CHECK_FALSE(e.message().empty());
  }
  CHECK_MESSAGE(thrown, "expected a ConfigError at " << where);
}

/// good_tuning() with the value at JSON pointer `ptr` set to `value`.
json tc_with(const std::string& ptr, const json& value) {
  json t = good_tuning();
  t[json::json_pointer(ptr)] = value;
  return t;
}

/// good_tuning() without the key at `ptr`.
json tc_without(const std::string& ptr) {
  json t = good_tuning();
  const json::json_pointer p(ptr);
  t[p.parent_pointer()].erase(p.back());
  return t;
}

// ------------------------------------------------------------- the command line

using test::TempDir;
using test::slurp;
using test::quoted;
using test::RunResult;
using test::run_ddtune;
using test::files_in;
using test::count_lines;
using test::without_wall_times;

}  // namespace

// ------------------------------------------------------------------ good input

TEST_CASE("tuning config: a good section is read field by field") {
  const TuningSetup s = parse_section(good_tuning());
  CHECK_FALSE(s.from_default);
  REQUIRE(s.problem.scenarios.size() == 1);
  const CostScenario& cs = s.problem.scenarios[0];
  CHECK(cs.name == "circle");
  CHECK(cs.weight == 2.0);
  CHECK(cs.scenario.sim.dt == 0.0025);
  CHECK(cs.scenario.sim.duration == 2.0);
  CHECK(cs.scenario.sim.initial_state.x == 0.8);
  CHECK(std::holds_alternative<CircleTarget>(cs.scenario.target));
  // The robot and motor are the config's (the paper's).
  const Config paper = test::paper_config(json::object());
  CHECK(cs.scenario.robot.m_body == paper.scenario.robot.m_body);
  CHECK(cs.scenario.motor.R_a == paper.scenario.motor.R_a);
  CHECK(cs.scenario.controller.integrator_init == IntegratorInit::kDerivativeConsistent);
  REQUIRE(cs.terms.size() == 2);
  // Terms come in JSON object order (nlohmann sorts keys): control_effort, rms_error.
  bool saw_rms = false, saw_effort = false;
  for (const CostTerm& t : cs.terms) {
    if (t.metric == MetricId::kRmsError) {
      saw_rms = true;
      CHECK(t.weight == 1.0);
      CHECK(t.scale == 1.0);
    }
    if (t.metric == MetricId::kControlEffort) {
      saw_effort = true;
      CHECK(t.weight == 0.05);
      CHECK(t.scale == 2.0);
    }
  }
  CHECK(saw_rms);
  CHECK(saw_effort);
  // The section's own constraint, then those of the default requirements.
  REQUIRE(s.problem.constraints.size() == 1 + requirement_constraints(s.requirements, s.requirement_margin).size());
  CHECK(s.problem.constraints[0].metric == MetricId::kPeakVoltage);
  CHECK(s.problem.constraints[0].max == 10.0);
  CHECK(s.problem.constraints[0].scenario == 0);
  CHECK(s.problem.divergence_penalty == 100.0);
  CHECK(s.problem.residual_period == 0.1);
  REQUIRE(s.space.dim() == 2);
  CHECK(s.space.free[0].index == 4);
  CHECK(s.space.free[0].lower == 0.01);
  CHECK(s.space.free[0].upper == 100.0);
  CHECK(s.space.free[0].scale == GainScale::kLog);
  CHECK(s.space.free[1].index == 5);
  CHECK(s.space.free[1].lower == default_free_gain(5).lower);
  CHECK(s.space.free[1].upper == default_free_gain(5).upper);
  for (int i = 0; i < Gains::kSize; ++i) CHECK(s.space.start[i] == paper.gains[i]);
  CHECK(s.options.method == "LN_BOBYQA");
  CHECK(s.options.budget == 50);
  CHECK(s.options.seed == 3u);
  CHECK(s.methods.size() == 8);  // the default comparison list

  SUBCASE("linear scale allows a zero lower bound; methods list; tuning-wide terms") {
    json t = good_tuning();
    t["scale"] = "linear";
    t["bounds"]["KP_tau"] = {0.0, 10.0};
    t["methods"] = {"LN_BOBYQA", "multistart"};
    t["terms"] = {{"energy", 1}};
    t["scenarios"][0].erase("terms");  // takes the tuning-wide terms
    t["divergence_penalty"] = 50;
    t["residual_period"] = 0.02;
    const TuningSetup u = parse_section(t);
    CHECK(u.space.free[0].scale == GainScale::kLinear);
    CHECK(u.space.free[0].lower == 0.0);
    CHECK(u.methods == std::vector<std::string>{"LN_BOBYQA", "multistart"});
    REQUIRE(u.problem.scenarios[0].terms.size() == 1);
    CHECK(u.problem.scenarios[0].terms[0].metric == MetricId::kEnergy);
    CHECK(u.problem.divergence_penalty == 50.0);
    CHECK(u.problem.residual_period == 0.02);
  }
  SUBCASE("no method: multistart") {
    const TuningSetup u = parse_section(tc_without("/method"));
    CHECK(u.options.method == "auto");
  }
}

TEST_CASE("tuning config: without a tuning section the robot-relative default problem is used") {
  const TuningSetup s = parse_tuning(test::paper_config(json::object()));
  CHECK(s.from_default);
  REQUIRE(s.problem.scenarios.size() == 6);
  const char* names[] = {"fixed_target", "near", "mid", "far", "line", "sine"};
  for (std::size_t i = 0; i < 6; ++i) CHECK(s.problem.scenarios[i].name == names[i]);
  CHECK(s.space.dim() == 6);
  CHECK(s.options.method == "auto");
  CHECK(s.options.budget == 1500);
  // Four requirements per stationary target, three per moving one.
  CHECK(s.requirements.size() == 4 * 4 + 2 * 3);
}

// ------------------------------------------------------------------- bad input

TEST_CASE("tuning config: bad sections are rejected naming the field") {
  // Keys.
  expect_error(tc_with("/xyz", 1), "/tuning/xyz");
  expect_error(tc_with("/scenarios/0/xyz", 1), "/tuning/scenarios/0/xyz");
  expect_error(tc_with("/constraints/0/xyz", 1), "/tuning/constraints/0/xyz");
  // Scenarios.
  expect_error(tc_with("/scenarios", json::array()), "/tuning/scenarios");
  expect_error(tc_with("/scenarios", json::object()), "/tuning/scenarios");
  expect_error(tc_with("/scenarios/0/weight", -1), "/tuning/scenarios/0/weight");
  expect_error(tc_without("/scenarios/0/simulation"), "/tuning/scenarios/0/simulation");
  expect_error(tc_without("/scenarios/0/terms"), "/tuning/scenarios/0/terms");
  // Terms.
  expect_error(tc_with("/scenarios/0/terms/xyz", 1), "/tuning/scenarios/0/terms/xyz");
  expect_error(tc_with("/scenarios/0/terms", json::object()), "/tuning/scenarios/0/terms");
  expect_error(tc_with("/scenarios/0/terms/rms_error", -1), "/tuning/scenarios/0/terms/rms_error");
  expect_error(tc_with("/scenarios/0/terms/rms_error", "big"), "/tuning/scenarios/0/terms/rms_error");
  expect_error(tc_with("/scenarios/0/terms/control_effort/scale", 0), "/tuning/scenarios/0/terms/control_effort/scale");
  expect_error(tc_with("/scenarios/0/terms/control_effort/scale", -2), "/tuning/scenarios/0/terms/control_effort/scale");
  expect_error(tc_with("/scenarios/0/terms/control_effort/xyz", 1), "/tuning/scenarios/0/terms/control_effort/xyz");
  // Errors inside a scenario's simulation, target and metrics are re-pointed into it.
  expect_error(tc_with("/scenarios/0/simulation/duration", -1), "/tuning/scenarios/0/simulation/duration");
  expect_error(tc_with("/scenarios/0/simulation/dt", 0), "/tuning/scenarios/0/simulation/dt");
  expect_error(tc_with("/scenarios/0/target/radius", -1), "/tuning/scenarios/0/target/radius");
  expect_error(tc_with("/scenarios/0/target/type", "spiral"), "/tuning/scenarios/0/target/type");
  expect_error(tc_with("/scenarios/0/metrics", {{"from", 5.0}}), "/tuning/scenarios/0/metrics/from");
  // Free gains and bounds.
  expect_error(tc_with("/free", {"KP_tau", "K9"}), "/tuning/free/1");
  expect_error(tc_with("/free", {"KP_tau", "KP_tau"}), "/tuning/free/1");
  expect_error(tc_with("/free", json::array()), "/tuning/free");
  expect_error(tc_with("/bounds/KP_tau", {5.0, 5.0}), "/tuning/bounds/KP_tau");
  expect_error(tc_with("/bounds/KP_tau", {10.0, 1.0}), "/tuning/bounds/KP_tau");
  expect_error(tc_with("/bounds/KP_tau", {0.0, 10.0}), "/tuning/bounds/KP_tau");   // log scale
  expect_error(tc_with("/bounds/KP_tau", {-1.0, 10.0}), "/tuning/bounds/KP_tau");  // log scale
  expect_error(tc_with("/bounds/KP_tau", {1.0}), "/tuning/bounds/KP_tau");
  expect_error(tc_with("/scale", "cubic"), "/tuning/scale");
  // Options.
  expect_error(tc_with("/method", "LN_NOSUCH"), "/tuning/method");
  expect_error(tc_with("/budget", 0), "/tuning/budget");
  expect_error(tc_with("/budget", 2.5), "/tuning/budget");
  expect_error(tc_with("/seed", -1), "/tuning/seed");
  expect_error(tc_with("/methods", {"LN_BOBYQA", "LN_NOSUCH"}), "/tuning/methods/1");
  expect_error(tc_with("/divergence_penalty", 0), "/tuning/divergence_penalty");
  expect_error(tc_with("/residual_period", -0.1), "/tuning/residual_period");
  // Constraints.
  expect_error(tc_with("/constraints/0/scenario", "nowhere"), "/tuning/constraints/0/scenario");
  expect_error(tc_with("/constraints/0/max", 0), "/tuning/constraints/0/max");
  expect_error(tc_with("/constraints/0/max", -1), "/tuning/constraints/0/max");
  expect_error(tc_with("/constraints/0/metric", "xyz"), "/tuning/constraints/0/metric");
  expect_error(tc_without("/constraints/0/max"), "/tuning/constraints/0/max");
  expect_error(tc_with("/constraints", json::object()), "/tuning/constraints");
}

TEST_CASE("tuning config: a negative weight in a term's object form names the weight field") {
  // Like scale (".../control_effort/scale"), the error should name the field
  // that is wrong, ".../control_effort/weight".
  expect_error(tc_with("/scenarios/0/terms/control_effort/weight", -1),
               "/tuning/scenarios/0/terms/control_effort/weight");
}

TEST_CASE("tuning config: load_tuning_config accepts a file whose own target is not stationary") {
  // The file gives robot, motor (base paper) and its own circle target; what it
  // leaves out comes from the bundled default. The default's stationary
  // "position" must not be merged into the file's circle target.
  TempDir tmp("tuning_config_circle_target");
  const fs::path cfg = tmp.write("cfg.json", R"({
    "base": "paper",
    "target": {"type": "circle", "center": [0, 0], "radius": 1, "rate": 0.5}
  })");
  Config c;
  try {
    c = load_tuning_config(cfg);
  } catch (const ConfigError& e) {
    const std::string what = e.what();
    FAIL_CHECK("load_tuning_config threw: " << what);
    return;
  }
  CHECK(c.target_type == "circle");
  CHECK(std::holds_alternative<CircleTarget>(c.scenario.target));
}

TEST_CASE("tuning config: load_tuning_config fills in the default and lets the file's tuning keys override it") {
  TempDir tmp("tuning_config_merge");
  const fs::path cfg = tmp.write("cfg.json", R"({"base": "paper", "tuning": {"budget": 40, "free": ["K3"]}})");
  const Config c = load_tuning_config(cfg);
  const TuningSetup s = parse_tuning(c);
  CHECK(s.problem.scenarios.size() == 6);  // the default scenarios
  CHECK(s.options.budget == 40);
  REQUIRE(s.space.dim() == 1);
  CHECK(s.space.free[0].index == 2);
}

TEST_CASE("tuning config: ddtune tune with a bad tuning section exits 2 with one error line and writes nothing") {
  struct Bad {
    const char* name;
    json tuning;
    std::string where;
  };
  json bad_scenario = good_tuning();
  bad_scenario["scenarios"][0]["simulation"]["duration"] = -1;
  json bad_metric = good_tuning();
  bad_metric["scenarios"][0]["terms"]["xyz"] = 1;
  const std::vector<Bad> cases = {
      {"budget 0", {{"budget", 0}}, "/tuning/budget"},
      {"unknown metric", bad_metric, "/tuning/scenarios/0/terms/xyz"},
      {"bad duration", bad_scenario, "/tuning/scenarios/0/simulation/duration"},
  };
  TempDir tmp("tuning_config_cli_bad");
  for (const Bad& b : cases) {
    CAPTURE(b.name);
    const fs::path cfg = tmp.write("bad.json", json{{"base", "paper"}, {"tuning", b.tuning}}.dump(2));
    const fs::path out = tmp.path / "out";
    fs::remove_all(out);
    fs::create_directories(out);
    const RunResult r = run_ddtune(tmp, "", "tune " + quoted(cfg) + " --out " + quoted(out));
    INFO("stderr was: " << r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.rfind("error: " + b.where + ": ", 0) == 0);
    CHECK(files_in(out) == 0);
  }
}

TEST_CASE("tuning config: ddtune compare writes the same comparison.json with 1 and 2 threads") {
  TempDir tmp("tuning_config_cli_compare");
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.0025}, {"duration", 2.0}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  json tuning = good_tuning();
  tuning["scenarios"].push_back(json::parse(R"({
      "name": "step",
      "simulation": {"dt": 0.0025, "duration": 2},
      "target": {"type": "stationary", "position": [1, 0.5]},
      "terms": {"rms_error": 1, "overshoot": {"weight": 1, "scale": 0.05}}
    })"));
  tuning["free"] = {"K3", "KP_tau", "KI_tau"};
  tuning["budget"] = 20;
  tuning["seed"] = 2;
  tuning["methods"] = {"LN_BOBYQA", "multistart"};
  doc["tuning"] = tuning;
  const fs::path cfg = tmp.write("cfg.json", doc.dump(2));
  std::vector<json> results;
  for (const char* threads : {"1", "2"}) {
    const fs::path out = tmp.path / (std::string("out") + threads);
    const RunResult r =
        run_ddtune(tmp, std::string("OMP_NUM_THREADS=") + threads, "compare " + quoted(cfg) + " --out " + quoted(out) + " --no-plots");
    INFO("stderr was: " << r.err);
    REQUIRE(r.status == 0);
    REQUIRE(fs::exists(out / "comparison.json"));
    results.push_back(json::parse(slurp(out / "comparison.json")));
  }
  const json& j = results[0];
  CHECK(j.at("budget") == 20);
  REQUIRE(j.at("methods").size() == 4);
  std::vector<std::string> names;
  for (const json& m : j.at("methods")) names.push_back(m.at("method").get<std::string>());
  CHECK(names == std::vector<std::string>{"start", "staircase", "LN_BOBYQA", "multistart"});
  for (const json& m : j.at("methods"))
    if (m.at("method") != "staircase") CHECK(m.at("evaluations").get<long>() <= 20);
  // Wall times are measured; everything else is the same bits.
  const json a = without_wall_times(results[0]), b = without_wall_times(results[1]);
  CHECK(a.dump().find("wall") == std::string::npos);
  CHECK(a == b);
  CHECK(a.dump() == b.dump());
}

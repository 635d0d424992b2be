// Hostile input, part 2 (review issue 8): runs that cannot finish are refused
// in validation, before any computing, naming the field (docs/CONFIG.md,
// "Limits on input").
#include <doctest/doctest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/rollout.h"
#include "experiments/config/config.h"
#include "experiments/config/run_limits.h"
#include "tests/support/program.h"
#include "tuner/search/staircase.h"

namespace {

using namespace ddtune;
using namespace ddtune::test::program;

json limits_paper_doc() {
  return {{"base", "paper"},
          {"simulation", {{"dt", 0.001}, {"duration", 1.0}}},
          {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
}

std::string limits_where_of(const json& doc) {
  try {
    parse_config(resolve_base(doc, "."));
  } catch (const ConfigError& e) {
    return e.where();
  }
  return "";
}

/// Runs `command CONFIG --out OUT` on `doc`; checks exit 2, one line naming `where`, no output, quickly.
void check_refused(const std::string& command, const json& doc, const std::string& where) {
  TempDir tmp("limits_" + command);
  const fs::path cfg = tmp.write("c.json", doc.dump());
  const fs::path out = tmp.path / "out";
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = run_ddtune(tmp, command + " " + quoted(cfg) + " --out " + quoted(out));
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  INFO(command << " stderr was: " << r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind("error: " + where + ": ", 0) == 0);
  CHECK(files_in(out) == 0);
  CHECK(s < 5.0);
}

}  // namespace

TEST_CASE("limits: steps per run at most 1e9, named at /simulation/duration") {
  json d = limits_paper_doc();
  d["simulation"]["duration"] = 1e6;  // exactly 1e9 steps: accepted by validation
  CHECK(limits_where_of(d).empty());
  d["simulation"]["duration"] = 1.000001e6;
  CHECK(limits_where_of(d) == "/simulation/duration");
  d["simulation"]["dt"] = 5e-324;  // duration / dt overflows to inf
  CHECK(limits_where_of(d) == "/simulation/duration");
}

TEST_CASE("limits: simulate's trajectory rows are bounded, named at /simulation/output_every") {
  SimOptions s;
  s.dt = 0.001;
  s.duration = 1000.0;  // 1e6 steps
  s.output_every = 1;
  CHECK(trajectory_rows(s) == 1000001);
  CHECK_THROWS_AS(check_trajectory_rows(s), ConfigError);
  s.output_every = 2;
  CHECK(trajectory_rows(s) == 500001);
  CHECK_NOTHROW(check_trajectory_rows(s));

  json d = limits_paper_doc();
  d["simulation"]["duration"] = 1e5;  // 1e8 steps, one row each
  check_refused("simulate", d, "/simulation/output_every");
}

TEST_CASE("limits: the inductive motor's automatic sub-steps at most 1000, named at /motor/L_a") {
  json d = limits_paper_doc();
  d["motor"] = {{"inductance", true}};
  CHECK(limits_where_of(d).empty());  // the paper's motor: 3 exponential sub-steps
  for (double L : {1e-300, 5e-324}) {
    d["motor"]["L_a"] = L;  // ceil(10 dt R_a / L_a) is 1e298 or inf
    CAPTURE(L);
    CHECK(limits_where_of(d) == "/motor/L_a");
  }
  // Given sub-steps replace the automatic count; the bound of those holds.
  d["simulation"]["substeps"] = 4;
  CHECK(limits_where_of(d).empty());
  d["motor"]["L_a"] = 1e-300;
  d["simulation"].erase("substeps");
  check_refused("simulate", d, "/motor/L_a");

  // The conversion in rollout.h is defined for any input, valid or not.
  Scenario sc = parse_config(resolve_base(limits_paper_doc(), ".")).scenario;
  sc.motor.inductance = true;
  for (double L : {5e-324, 1e-300, 0.0, -1.0, std::nan("")}) {
    sc.motor.L_a = L;
    const int m = substeps_per_step(sc);
    CAPTURE(L);
    CHECK(m >= 1);
    CHECK(m <= kMaxSubsteps);
  }
  sc.motor.L_a = 8.7e-4 * sc.motor.R_a / 1.0;  // tau_e = 0.87 ms
  // Sampled without a current limit: exponential stages, max(2, ceil(2 dt R_a / L_a)) = 3 at dt = 1 ms.
  REQUIRE(exponential_motor(sc));
  CHECK(substeps_per_step(sc) == std::max(2, static_cast<int>(std::ceil(2 * sc.sim.dt * sc.motor.R_a / sc.motor.L_a))));
  CHECK(substeps_per_step(sc) == 3);
  // The continuous controller (or a current limit): classical RK4, ceil(10 dt R_a / L_a) = 12.
  Scenario ideal = sc;
  ideal.deployment.reset();
  ideal.controller.mode = ControllerMode::kContinuous;
  CHECK_FALSE(exponential_motor(ideal));
  CHECK(substeps_per_step(ideal) == static_cast<int>(std::ceil(sc.sim.dt * sc.motor.R_a / sc.motor.L_a / 0.1)));
  CHECK(substeps_per_step(ideal) == 12);
  Scenario limited = sc;
  limited.deployment->current_limit = 5;
  CHECK_FALSE(exponential_motor(limited));
  CHECK(substeps_per_step(limited) == 12);
}

TEST_CASE("limits: a sampled period must be finite, at most the duration and a whole multiple of dt") {
  json d = limits_paper_doc();
  d["controller"] = {{"mode", "sampled"}, {"period", 0.01}};
  CHECK(limits_where_of(d).empty());
  d["controller"]["period"] = 1.0;  // equal to the duration
  CHECK(limits_where_of(d).empty());
  for (double p : {1e308, 1.001, 1e20, 0.0105}) {
    d["controller"]["period"] = p;
    CAPTURE(p);
    CHECK(limits_where_of(d) == "/controller/period");
  }
  d["controller"]["period"] = 1e308;
  check_refused("simulate", d, "/controller/period");
}

TEST_CASE("limits: a tuning scenario has at most 1e7 steps, named at its duration") {
  json d = limits_paper_doc();
  d["tuning"] = {{"scenarios",
                  {{{"name", "ok"},
                    {"simulation", {{"dt", 0.001}, {"duration", 1.0}}},
                    {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                    {"terms", {{"rms_error", 1}}}},
                   {{"name", "long"},
                    {"simulation", {{"dt", 0.001}, {"duration", 1e4}}},  // 1e7 steps: accepted
                    {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                    {"terms", {{"rms_error", 1}}}}}},
                 {"budget", 2}};
  SimOptions s;
  s.dt = 0.001;
  s.duration = 1e4;
  CHECK_NOTHROW(check_tuning_steps(s, "/tuning/scenarios/1"));
  d["tuning"]["scenarios"][1]["simulation"]["duration"] = 1e4 + 0.001;
  for (const char* cmd : {"tune", "compare", "staircase", "sensitivity"})
    check_refused(cmd, d, "/tuning/scenarios/1/simulation/duration");
  // simulate checks the tuning section too.
  check_refused("simulate", d, "/tuning/scenarios/1/simulation/duration");
}

TEST_CASE("limits: the staircase's own step scenarios are bounded at the config's dt") {
  // Its longest step runs kStaircaseLongestStep s at /simulation/dt, whatever the
  // tuning scenarios' durations: at dt 1e-6 that is 2e7 steps, refused up front.
  SimOptions s;
  s.dt = kStaircaseLongestStep / 1e7;
  CHECK_NOTHROW(check_staircase_steps(s));
  s.dt *= 0.999;
  CHECK_THROWS_AS(check_staircase_steps(s), ConfigError);
  json d = limits_paper_doc();
  d["simulation"]["dt"] = 1e-6;
  d["simulation"]["duration"] = 1.0;
  check_refused("staircase", d, "/simulation/dt");
}

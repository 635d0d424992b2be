// `ddtune compare --controllers` and `controller.law` as a user meets them.
#include <doctest/doctest.h>

#include <nlohmann/json.hpp>

#include "tests/support/process.h"

using namespace ddtune::test;
using nlohmann::json;

namespace {

// One short line scenario at a coarse step, so that a run takes a second or two.
const char* kConfig = R"({"base": "paper", "tuning": {"method": "LN_BOBYQA", "budget": 30,
  "scenarios": [{"name": "line", "simulation": {"duration": 2, "dt": 0.005},
                 "target": {"type": "line", "start": [0, 0.5], "speed": 0.5, "heading": 0},
                 "terms": {"rms_error": 1}}],
  "requirements": [{"metric": "rms_error", "limit": 1, "scenario": "line"}]}})";

}  // namespace

TEST_CASE("cli compare --controllers: one table of every law tuned alike; bad names are exit code 2") {
  TempDir tmp("cli_controllers");
  const fs::path cfg = tmp.write("c.json", kConfig);
  const auto r = run_ddtune(tmp, "compare " + quoted(cfg) + " --controllers nlpid,kanayama,samson,fblin --no-plots --out " +
                                     quoted(tmp.path / "o"));
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = json::parse(slurp(tmp.path / "o" / "controllers.json"));
  REQUIRE(j.at("controllers").size() == 4);
  for (const json& c : j.at("controllers")) {
    CAPTURE(c.at("law").get<std::string>());
    CHECK(c.at("cost").get<double>() <= c.at("start_cost").get<double>());
    CHECK(c.at("per_scenario").size() == 1);
    CHECK(c.contains("peak_voltage"));
    CHECK(c.contains("worst_saturation_fraction"));
    CHECK(c.at("requirements_pass").is_boolean());
    const fs::path tc = tmp.path / "o" / "controllers" / (c.at("law").get<std::string>() + "_tuned_config.json");
    REQUIRE(fs::exists(tc));
    CHECK(json::parse(slurp(tc)).at("controller").at("law") == c.at("law"));
    CHECK(run_ddtune(tmp, "simulate " + quoted(tc) + " --out " + quoted(tmp.path / "sim")).status == 0);
  }
  CHECK(j.at("controllers")[1].at("free_gains") == json({"K1", "K2", "K3", "KP_tau", "KI_tau"}));
  CHECK(count_lines(slurp(tmp.path / "o" / "controllers.csv")) == 5);
  const fs::path bad = tmp.path / "bad";
  check_bad_input(run_ddtune(tmp, "compare " + quoted(cfg) + " --controllers nlpid,pid --out " + quoted(bad)),
                  "error: --controllers:", bad);
}

TEST_CASE("cli: export refuses a law other than the NL-PID") {
  TempDir tmp("cli_export_law");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "controller": {"law": "kanayama", "integrator_init": "zero"}})");
  const fs::path out = tmp.path / "o";
  check_bad_input(run_ddtune(tmp, "export " + quoted(cfg) + " --out " + quoted(out)), "error: /controller/law:", out);
}

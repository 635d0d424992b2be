// `ddtune pareto` as a user runs it: the outputs, the same bits with 1 and 2
// threads, bad input as exit code 2.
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
  "requirements": [{"metric": "rms_error", "limit": 1, "scenario": "line"}]},
  "pareto": {"population": 12, "generations": 3, "seed": 5}})";

}  // namespace

TEST_CASE("cli pareto: outputs, marked points, tuned configs, and the same bits with 1 and 2 threads") {
  TempDir tmp("cli_pareto");
  const fs::path cfg = tmp.write("c.json", kConfig);
  const auto r1 = run_ddtune(tmp, "OMP_NUM_THREADS=1", "pareto " + quoted(cfg) + " --out " + quoted(tmp.path / "a"));
  INFO(r1.err);
  REQUIRE(r1.status == 0);
  const auto r2 = run_ddtune(tmp, "OMP_NUM_THREADS=2", "pareto " + quoted(cfg) + " --out " + quoted(tmp.path / "b"));
  REQUIRE(r2.status == 0);
  const std::string a = slurp(tmp.path / "a" / "pareto.json"), b = slurp(tmp.path / "b" / "pareto.json");
  // Wall times appear only inside the single-objective run's record: compare without them.
  json ja = json::parse(a), jb = json::parse(b);
  for (json* j : {&ja, &jb}) (*j)["marked"]["single_objective"].erase("wall");
  CHECK(ja.at("front") == jb.at("front"));
  CHECK(ja.at("hypervolume") == jb.at("hypervolume"));
  CHECK(slurp(tmp.path / "a" / "pareto_front.csv") == slurp(tmp.path / "b" / "pareto_front.csv"));

  const json& front = ja.at("front");
  REQUIRE(front.size() >= 1);
  // The objectives first in each point (the report's scatter takes the first two numbers).
  CHECK(nlohmann::ordered_json::parse(a).at("front")[0].begin().key() == "tracking");
  for (const char* k : {"tracking", "effort", "saturation", "cost", "requirements_pass", "K1", "KI_tau", "per_scenario"})
    CHECK(front[0].contains(k));
  const json& hv = ja.at("hypervolume");
  REQUIRE(hv.size() == 4);  // the initial population and 3 generations
  for (std::size_t g = 1; g < hv.size(); ++g) CHECK(hv[g].at("hypervolume") >= hv[g - 1].at("hypervolume"));
  CHECK(ja.at("evaluations") == 12 * 4);
  for (const char* m : {"configured", "knee", "weighted", "single_objective"}) CHECK(ja.at("marked").contains(m));
  // Every exported point is a configuration `simulate` runs.
  for (const char* f : {"knee_tuned_config.json", "weighted_tuned_config.json", "front/000_tuned_config.json"}) {
    CAPTURE(std::string(f));
    REQUIRE(fs::exists(tmp.path / "a" / f));
    const auto s = run_ddtune(tmp, "simulate " + quoted(tmp.path / "a" / f) + " --out " + quoted(tmp.path / "sim"));
    CHECK(s.status == 0);
  }
  const json knee = json::parse(slurp(tmp.path / "a" / "knee_tuned_config.json"));
  const json& kp = front[ja.at("knee").at("index").get<std::size_t>()];
  CHECK(knee.at("controller").at("K1") == kp.at("K1"));
}

TEST_CASE("cli pareto: bad input is exit code 2 naming the field") {
  TempDir tmp("cli_pareto_bad");
  const fs::path out = tmp.path / "o";
  json doc = json::parse(kConfig);
  doc["pareto"]["population"] = 10;
  auto r = run_ddtune(tmp, "pareto " + quoted(tmp.write("c.json", doc.dump())) + " --out " + quoted(out));
  check_bad_input(r, "error: /pareto/population:", out);
  doc = json::parse(kConfig);
  doc["pareto"]["objectives"] = json::array({{{"metric", "rms_error"}}, {{"metric", "speed"}}});
  r = run_ddtune(tmp, "pareto " + quoted(tmp.write("c.json", doc.dump())) + " --out " + quoted(out));
  check_bad_input(r, "error: /pareto/objectives/1/metric:", out);
  doc = json::parse(kConfig);
  doc["pareto"]["colour"] = 1;
  r = run_ddtune(tmp, "pareto " + quoted(tmp.write("c.json", doc.dump())) + " --out " + quoted(out));
  check_bad_input(r, "error: /pareto/colour:", out);
  doc = json::parse(kConfig);
  doc["pareto"]["weights"] = {1, 2};
  r = run_ddtune(tmp, "pareto " + quoted(tmp.write("c.json", doc.dump())) + " --out " + quoted(out));
  check_bad_input(r, "error: /pareto/weights:", out);
}

TEST_CASE("cli pareto: --quiet silences the single-objective run's progress lines, not the outputs") {
  TempDir tmp("cli_pareto_quiet");
  const fs::path cfg = tmp.write("c.json", kConfig);
  const auto loud = run_ddtune(tmp, "pareto " + quoted(cfg) + " --no-plots --out " + quoted(tmp.path / "a"));
  INFO(loud.err);
  REQUIRE(loud.status == 0);
  CHECK(loud.err.find("pareto: 30/30 evaluations, best") != std::string::npos);
  CHECK(loud.err.find("pareto: single-objective optimum") != std::string::npos);
  const auto quiet = run_ddtune(tmp, "pareto " + quoted(cfg) + " --no-plots --quiet --out " + quoted(tmp.path / "b"));
  INFO(quiet.err);
  REQUIRE(quiet.status == 0);
  CHECK(quiet.err.find("evaluations, best") == std::string::npos);
  CHECK(quiet.err.find("single-objective optimum") == std::string::npos);
  CHECK(quiet.err.find("non-dominated points") != std::string::npos);  // the summary stays
  // The same front either way: watching never changes the search.
  CHECK(json::parse(slurp(tmp.path / "a" / "pareto.json")).at("front") ==
        json::parse(slurp(tmp.path / "b" / "pareto.json")).at("front"));
}

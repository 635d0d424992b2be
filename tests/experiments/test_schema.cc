// The documents derived from the field and metric tables are the committed
// ones (docs/CONFIG.md, docs/config.schema.json, docs/metrics.schema.json:
// regenerate with `build/ddtune schema --write docs`), every bundled
// configuration validates against the configuration schema, and every JSON
// output validates against its schema in docs/ and carries its provenance.
#include <doctest/doctest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/params.h"
#include "cost/problem.h"
#include "experiments/config.h"
#include "experiments/config_schema.h"
#include "experiments/tuning_config.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"
#include "tests/support/schema.h"

using namespace ddtune;
using namespace ddtune::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path docs() { return fs::path(DDTUNE_SOURCE_DIR) / "docs"; }

std::vector<std::string> schema_errors(const std::string& schema_file, const json& doc) {
  const SchemaValidator v(json::parse(slurp(docs() / schema_file)));
  return v.validate(doc);
}

void check_valid(const std::string& schema_file, const json& doc) {
  const auto errors = schema_errors(schema_file, doc);
  INFO(schema_file << ":\n" << joined_errors(errors));
  CHECK(errors.empty());
}

void check_provenance(const json& doc, const std::string& output, bool with_seed) {
  REQUIRE(doc.contains("provenance"));
  const json& p = doc.at("provenance");
  CHECK(p.at("output") == output);
  CHECK(p.at("ddtune_version").get<std::string>().size() > 0);
  CHECK(p.at("config_hash").get<std::string>().rfind("fnv1a64:", 0) == 0);
  CHECK(p.at("seed").is_null() == !with_seed);
}

// A problem that tunes in a second: one short scenario, three free gains.
json quick_doc() {
  return {{"base", "paper"},
          {"simulation", {{"dt", 0.01}, {"duration", 1.0}, {"output_every", 10}}},
          {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
          {"tuning",
           {{"scenarios",
             {{{"name", "short"},
               {"simulation", {{"dt", 0.01}, {"duration", 1.0}}},
               {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
               {"terms", {{"rms_error", 1}}}}}},
            {"free", {"K3", "KP_tau", "KI_tau"}},
            {"budget", 30},
            {"method", "LN_BOBYQA"},
            {"methods", {"GN_CRS2_LM", "LN_BOBYQA"}}}}};
}

}  // namespace

TEST_CASE("schema: the generated docs are the committed ones (regenerate: ddtune schema --write docs)") {
  const std::string config_md = slurp(docs() / "CONFIG.md");
  for (const auto& doc : generated_docs(config_md)) {  // not a structured binding: CAPTURE is a lambda (clang 14)
    const std::string& name = doc.first;
    CAPTURE(name);
    CHECK_MESSAGE(slurp(docs() / name) == doc.second,
                  "docs/" << name << " differs from the field tables: run build/ddtune schema --write docs");
  }
}

TEST_CASE("schema: every output schema holds the same provenance object") {
  const json expected = json::parse(provenance_schema().dump());
  for (const char* f : {"tuning", "comparison", "staircase", "bench"}) {
    CAPTURE(f);
    const json s = json::parse(slurp(docs() / (std::string(f) + ".schema.json")));
    CHECK(s.at("$defs").at("provenance") == expected);
  }
  CHECK(json::parse(slurp(docs() / "sensitivity.schema.json")).at("properties").at("provenance") == expected);
  CHECK(json::parse(slurp(docs() / "metrics.schema.json")).at("properties").at("provenance") == expected);
}

TEST_CASE("schema: every field of the tables is in the schema, and defaults are the structs'") {
  const json s = json::parse(config_schema().dump());
  const json& robot = s.at("properties").at("robot").at("properties");
  CHECK(robot.size() == field_table<RobotParams>()[0].fields.size());
  CHECK(robot.at("m_body").at("exclusiveMinimum") == 0);
  CHECK(robot.at("viscous_friction").at("default") == 0.0);
  const json& sim = s.at("properties").at("simulation").at("properties");
  CHECK(sim.at("dt").at("default") == SimOptions{}.dt);
  CHECK(sim.at("substeps").at("maximum") == kMaxSubsteps);
  const json& ctl = s.at("properties").at("controller").at("properties");
  CHECK(ctl.at("anti_windup").at("enum") == json({"none", "clamp", "back_calculation"}));
  CHECK(ctl.at("integrator_init").at("default") == "zero");
  for (const auto& name : metric_names()) CHECK(json::parse(metrics_schema().dump()).at("properties").contains(name));
}

TEST_CASE("schema: the bundled profiles and test robots validate against docs/config.schema.json") {
  int files = 0;
  for (const char* dir : {"experiments/robots", "experiments/paper", "experiments/tuning", "tests/data/robots"}) {
    for (const auto& f : fs::directory_iterator(fs::path(DDTUNE_SOURCE_DIR) / dir)) {
      if (f.path().extension() != ".json") continue;
      CAPTURE(f.path());
      check_valid("config.schema.json", json::parse(slurp(f.path())));
      ++files;
    }
  }
  CHECK(files >= 5);
  // And the schema refuses what the parser refuses.
  CHECK_FALSE(schema_errors("config.schema.json", {{"robot", {{"m_body", -1}}}}).empty());
  CHECK_FALSE(schema_errors("config.schema.json", {{"robot", {{"m_bodyy", 1}}}}).empty());
  CHECK_FALSE(schema_errors("config.schema.json", {{"controller", {{"anti_windup", "Clamp"}}}}).empty());
  CHECK_FALSE(schema_errors("config.schema.json", {{"target", {{"type", "line"}, {"position", {1, 2}}}}}).empty());
}

TEST_CASE("schema: simulate, tune, compare, staircase and bench outputs validate and carry provenance") {
  TempDir tmp("schema_outputs");
  const fs::path cfg = tmp.write("c.json", quick_doc().dump());
  const std::string c = quoted(cfg);

  REQUIRE(run_ddtune(tmp, "simulate " + c + " --out " + quoted(tmp.path / "sim")).status == 0);
  const json metrics = json::parse(slurp(tmp.path / "sim" / "metrics.json"));
  check_valid("metrics.schema.json", metrics);
  check_provenance(metrics, "metrics", false);

  REQUIRE(run_ddtune(tmp, "tune " + c + " --seed 3 --out " + quoted(tmp.path / "tune")).status == 0);
  const json tuning = json::parse(slurp(tmp.path / "tune" / "tuning.json"));
  check_valid("tuning.schema.json", tuning);
  check_provenance(tuning, "tuning", true);
  CHECK(tuning.at("provenance").at("seed") == 3);
  // NLopt's result by name, and its code.
  CHECK(tuning.at("details").at("nlopt_result") == "MAXEVAL_REACHED");
  CHECK(tuning.at("details").at("nlopt_result_code") == 5);

  REQUIRE(run_ddtune(tmp, "compare " + c + " --seed 3 --no-plots --out " + quoted(tmp.path / "cmp")).status == 0);
  const json comparison = json::parse(slurp(tmp.path / "cmp" / "comparison.json"));
  check_valid("comparison.schema.json", comparison);
  check_provenance(comparison, "comparison", true);

  REQUIRE(run_ddtune(tmp, "staircase " + c + " --no-plots --max-sweeps 1 --out " + quoted(tmp.path / "st")).status ==
          0);
  const json staircase = json::parse(slurp(tmp.path / "st" / "staircase.json"));
  check_valid("staircase.schema.json", staircase);
  check_provenance(staircase, "staircase", false);

  const RunResult bench = run_ddtune(tmp, "bench --json --seconds 0.05 --config " + c);
  REQUIRE(bench.status == 0);
  const json b = json::parse(bench.out);
  check_valid("bench.schema.json", b);
  check_provenance(b, "bench", false);

  // Without mpirun: one rank, the plan run twice on this process.
  const RunResult bm = run_ddtune(tmp, "bench --mpi --json --seconds 0.05 --config " + c);
  REQUIRE(bm.status == 0);
  const json m = json::parse(bm.out);
  check_valid("bench_mpi.schema.json", m);
  check_provenance(m, "bench", false);
  CHECK(m.at("mpi").at("ranks") == 1);
  CHECK(m.at("mpi").at("rollouts") == m.at("mpi").at("chunks").get<long>() * batch_lanes());
}

TEST_CASE("schema: a ddtune output given as a configuration says what to pass instead") {
  TempDir tmp("schema_outputs_as_config");
  const fs::path out = tmp.path / "out";
  struct Case {
    const char* file;
    json doc;
    const char* says;
  };
  const json prov = {{"ddtune_version", "0.1.0"}, {"output", "tuning"}, {"config_hash", nullptr}, {"seed", nullptr}};
  const std::vector<Case> cases = {
      // by provenance
      {"tuning.json", {{"gains", {{"K1", 1}}}, {"provenance", prov}},
       "this is a tuning result (tuning.json); pass its tuned_config.json"},
      // by keys, as written before provenance
      {"comparison.json", {{"best_method", "auto"}, {"methods", json::array()}}, "this is a comparison result"},
      {"sensitivity.json", {{"local", json::object()}, {"sweeps", json::array()}, {"robustness", json::object()}},
       "this is a sensitivity result"},
      {"metrics.json", {{"rms_error", 1}, {"diverged", false}, {"peak_speed", 1}}, "this is the metrics.json"},
  };
  for (const Case& k : cases) {
    CAPTURE(k.file);
    const fs::path f = tmp.write(k.file, k.doc.dump());
    for (const char* command : {"simulate", "tune"})
      check_bad_input(run_ddtune(tmp, std::string(command) + " " + quoted(f) + " --out " + quoted(out)),
                      "error: " + f.string() + ": " + k.says, out);
  }
}

TEST_CASE("schema: simulate and bench take a robot-and-motor file with tune's defaults") {
  TempDir tmp("schema_robot_only");
  const json robot = json::parse(slurp(fs::path(DDTUNE_SOURCE_DIR) / "experiments/robots/paper.json"));
  const fs::path f = tmp.write("robot.json", json{{"robot", robot.at("robot")}, {"motor", robot.at("motor")}}.dump());
  const RunResult sim = run_ddtune(tmp, "simulate " + quoted(f) + " --out " + quoted(tmp.path / "sim"));
  INFO(sim.err);
  REQUIRE(sim.status == 0);
  // The default fixed target (5, 5) over 20 s at 1 ms: 20001 trajectory rows and a header.
  CHECK(count_lines(slurp(tmp.path / "sim" / "trajectory.csv")) == 20002);
  CHECK(run_ddtune(tmp, "bench --seconds 0.05 --config " + quoted(f)).status == 0);
  // A section the file gives is used as written: no key of the defaults is merged in.
  const Config given = load_run_config(tmp.write("with_controller.json",
                                                 json{{"base", "paper"},
                                                      {"simulation", {{"duration", 1.0}}},
                                                      {"target", {{"type", "stationary"}, {"position", {1, 1}}}}}
                                                     .dump()));
  CHECK(given.scenario.controller.anti_windup == AntiWindup::kNone);  // the defaults say clamp
}

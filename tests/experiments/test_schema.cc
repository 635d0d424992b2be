// The documents derived from the field and metric tables are the committed
// ones (docs/CONFIG.md, docs/config.schema.json, docs/metrics.schema.json:
// regenerate with `build/ddtune schema --write docs`), every bundled
// configuration validates against the configuration schema, and every JSON
// output validates against its schema in docs/ and carries its provenance.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "core/params.h"
#include "core/target_fields.h"
#include "cost/problem.h"
#include "experiments/config/config.h"
#include "experiments/config/config_schema.h"
#include "experiments/config/tuning_config.h"
#include "experiments/studies/calibration.h"
#include "experiments/studies/reproduce.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"
#include "tests/support/schema.h"

using namespace ddtune;
using namespace ddtune::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

fs::path docs() { return fs::path(DDTUNE_SOURCE_DIR) / "docs"; }

std::vector<std::string> schema_errors(const std::string& schema_file, const json& doc, bool listed_keys_only = false) {
  const SchemaValidator v(json::parse(slurp(docs() / schema_file)), listed_keys_only);
  return v.validate(doc);
}

// Valid, and (outputs) every key the writer emits is listed in the schema.
void check_valid(const std::string& schema_file, const json& doc) {
  const auto errors = schema_errors(schema_file, doc, schema_file != "config.schema.json");
  INFO(schema_file << ":\n" << joined_errors(errors));
  CHECK(errors.empty());
}

void check_provenance(const json& doc, const std::string& output, bool with_seed, bool with_config = true) {
  REQUIRE(doc.contains("provenance"));
  const json& p = doc.at("provenance");
  CHECK(p.at("output") == output);
  CHECK(p.at("ddtune_version").get<std::string>().size() > 0);
  if (with_config) CHECK(p.at("config_hash").get<std::string>().rfind("fnv1a64:", 0) == 0);
  else CHECK(p.at("config_hash").is_null());
  CHECK(p.at("seed").is_null() == !with_seed);
}

// A problem that tunes in a second: one short scenario, three free gains.
json quick_doc() {
  return {{"base", "paper"},
          {"deployment", "ideal"},  // (a 200 Hz controller needs a dt that divides 5 ms)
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
  for (const char* f : {"tuning", "comparison", "staircase", "bench", "rate_check", "export_report",
                        "paper_experiments", "calibration", "controllers", "wall_times", "pareto", "identification", "design"}) {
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

TEST_CASE("schema: the target section comes from the target tables") {
  const json s = json::parse(config_schema().dump());
  const json& target = s.at("properties").at("target");
  CHECK(target.at("properties").at("type").at("enum") == json(target_type_names()));
  std::size_t n = 0;
  for_each_target_type([&](const auto& t) {
    using S = typename std::decay_t<decltype(t)>::Spec;
    const json& v = target.at("oneOf").at(n++);
    CHECK(v.at("properties").at("type").at("const") == t.name);
    CHECK(v.at("properties").size() == field_table<S>()[0].fields.size() + 1);
    for (const Field<S>& f : field_table<S>()[0].fields) {
      const json& req = v.at("required");
      CHECK((std::find(req.begin(), req.end(), f.name) != req.end()) == f.required);
    }
  });
  CHECK(n == 6);
  const json& line = target.at("oneOf").at(1).at("properties");
  CHECK(line.at("start").at("default") == json({0.0, 0.0}));
  CHECK(line.at("speed").at("minimum") == 0);
  CHECK(target.at("oneOf").at(3).at("properties").at("x_speed").at("default") == SineTarget{}.x_speed);
  // The schema refuses what the parser refuses, and takes what it takes.
  const json circle = {{"type", "circle"}, {"center", {0, 0}}, {"radius", 1}, {"rate", -0.5}};
  CHECK(schema_errors("config.schema.json", {{"target", circle}}).empty());
  json bad = circle;
  bad["radius"] = 0;
  CHECK_FALSE(schema_errors("config.schema.json", {{"target", bad}}).empty());
  bad = circle;
  bad.erase("rate");
  CHECK_FALSE(schema_errors("config.schema.json", {{"target", bad}}).empty());
  // The interval rule, written once, in the parser's message and the schema's description.
  const Field<ZigzagSpec>* turn = find_field<ZigzagSpec>("turn");
  REQUIRE(turn != nullptr);
  CHECK(interval_rule(*turn) == "[min, max] with 0 <= min <= max <= pi");
  CHECK(target.at("oneOf").at(5).at("properties").at("turn").at("description").get<std::string>().find(
            interval_rule(*turn)) != std::string::npos);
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
  // Its final gains as a configuration: what simulate runs is the staircase's answer.
  const Config st_cfg = parse_config(json::parse(slurp(tmp.path / "st" / "staircase_tuned_config.json")));
  for (int i = 0; i < Gains::kSize; ++i)
    CHECK(st_cfg.gains[i] == staircase.at("final_gains").at(Gains::kNames[static_cast<std::size_t>(i)]).get<double>());
  CHECK(run_ddtune(tmp, "simulate " + quoted(tmp.path / "st" / "staircase_tuned_config.json") + " --no-plots --out " +
                            quoted(tmp.path / "st_sim"))
            .status == 0);

  const RunResult bench = run_ddtune(tmp, "bench --json --seconds 0.05 --multistart --config " + c);
  REQUIRE(bench.status == 0);
  const json b = json::parse(bench.out);
  check_valid("bench.schema.json", b);
  check_provenance(b, "bench", false);
  // The multistart one start after another and in lock step: the same answer.
  CHECK(b.at("multistart").at("same_result") == true);
  CHECK(b.at("multistart").at("evaluations") > 0);
  CHECK(b.at("multistart").at("evaluations") <= 16 * 20);

  // Without mpirun: one rank, the plan run twice on this process.
  const RunResult bm = run_ddtune(tmp, "bench --mpi --json --seconds 0.05 --config " + c);
  REQUIRE(bm.status == 0);
  const json m = json::parse(bm.out);
  check_valid("bench_mpi.schema.json", m);
  check_provenance(m, "bench", false);
  CHECK(m.at("mpi").at("ranks") == 1);
  CHECK(m.at("mpi").at("rollouts") == m.at("mpi").at("chunks").get<long>() * batch_lanes());
}

TEST_CASE("schema: rate-check and export outputs validate and carry provenance") {
  TempDir tmp("schema_rate_export");
  const fs::path cfg = tmp.write("c.json", quick_doc().dump());
  const std::string c = quoted(cfg);
  const RunResult rc = run_ddtune(tmp, "rate-check " + c + " --rates 100,50 --no-plots --out " + quoted(tmp.path / "rc"));
  INFO(rc.err);
  REQUIRE(rc.status == 0);
  const json rate_check = json::parse(slurp(tmp.path / "rc" / "rate_check.json"));
  check_valid("rate_check.schema.json", rate_check);
  check_provenance(rate_check, "rate_check", false);

  const RunResult ex = run_ddtune(tmp, "export " + c + " --rate 50 --rates 100,50 --no-plots --date 2026-01-02 --out " +
                                           quoted(tmp.path / "ex"));
  INFO(ex.err);
  REQUIRE(ex.status == 0);
  const json report = json::parse(slurp(tmp.path / "ex" / "export_report.json"));
  check_valid("export_report.schema.json", report);
  check_provenance(report, "export_report", false);
  const json ex_rate_check = json::parse(slurp(tmp.path / "ex" / "rate_check.json"));
  check_valid("rate_check.schema.json", ex_rate_check);
  // The same configuration, the same hash.
  CHECK(report.at("provenance").at("config_hash") == rate_check.at("provenance").at("config_hash"));
  // A key the writer adds without listing it in the schema fails the test.
  json extra = report;
  extra["at_rate"]["unlisted"] = 1;
  CHECK_FALSE(schema_errors("export_report.schema.json", extra).empty());
}

TEST_CASE("schema: reproduce's paper_experiments.json and calibration.json validate and carry provenance") {
  TempDir tmp("schema_reproduce");
  ReproduceOptions o;
  o.out = tmp.path.string();
  o.no_plots = true;
  o.quiet = true;
  write_paper_experiments(o);
  const json paper = json::parse(slurp(tmp.path / "paper_experiments.json"));
  check_valid("paper_experiments.schema.json", paper);
  check_provenance(paper, "paper_experiments", false, false);  // three configurations, each written whole
  CHECK(paper.at("paper_experiments").size() == 3);

  const Config fixed = parse_config(resolve_base(json{{"base", "paper/fixed_target"}}, "."));
  const json cal = json::parse(calibrate_to_paper(fixed).dump());
  check_valid("calibration.schema.json", cal);
  check_provenance(cal, "calibration", false);
  json extra = cal;
  extra["zero"]["unlisted"] = 1;
  CHECK_FALSE(schema_errors("calibration.schema.json", extra).empty());
}

TEST_CASE("schema: controllers.json and reproduce's wall_times.json validate and carry provenance") {
  TempDir tmp("schema_controllers");
  const fs::path cfg = tmp.write("c.json", quick_doc().dump());
  const std::string c = quoted(cfg);
  const RunResult cl = run_ddtune(tmp, "compare " + c + " --controllers nlpid,kanayama --seed 4 --no-plots --out " +
                                           quoted(tmp.path / "ctl"));
  INFO(cl.err);
  REQUIRE(cl.status == 0);
  nlohmann::ordered_json ctl = nlohmann::ordered_json::parse(slurp(tmp.path / "ctl" / "controllers.json"));
  check_valid("controllers.schema.json", json::parse(ctl.dump()));
  check_provenance(json::parse(ctl.dump()), "controllers", true);
  CHECK(ctl.at("provenance").at("seed") == 4);
  json extra = json::parse(ctl.dump());
  extra["controllers"][0]["per_scenario"][0]["unlisted"] = 1;
  CHECK_FALSE(schema_errors("controllers.schema.json", extra).empty());

  // reproduce moves the measured times of comparison.json and controllers.json into wall_times.json.
  REQUIRE(run_ddtune(tmp, "compare " + c + " --seed 4 --no-plots --out " + quoted(tmp.path / "cmp")).status == 0);
  nlohmann::ordered_json cmp = nlohmann::ordered_json::parse(slurp(tmp.path / "cmp" / "comparison.json"));
  const json walls = json::parse(take_wall_times(cmp, ctl, load_tuning_config(cfg), 4).dump());
  check_valid("wall_times.schema.json", walls);
  check_provenance(walls, "wall_times", true);
  CHECK(walls.at("provenance").at("config_hash") == json::parse(ctl.dump()).at("provenance").at("config_hash"));
  CHECK(walls.at("methods").size() == cmp.at("methods").size());
  CHECK(walls.at("controllers").size() == 2);
  CHECK(walls.at("controllers").at("kanayama").at("wall_time_s").get<double>() >= 0);
  // What stays in the tracked files has no measured time, and still validates.
  CHECK(cmp.dump().find("wall") == std::string::npos);
  CHECK(ctl.dump().find("wall") == std::string::npos);
  check_valid("controllers.schema.json", json::parse(ctl.dump()));
  json bad = walls;
  bad["methods"]["LN_BOBYQA"]["unlisted"] = 1;
  CHECK_FALSE(schema_errors("wall_times.schema.json", bad).empty());
}

TEST_CASE("schema: pareto.json validates and carries provenance") {
  TempDir tmp("schema_pareto");
  json doc = quick_doc();
  doc["pareto"] = {{"population", 8}, {"generations", 2}, {"seed", 6}};
  const fs::path cfg = tmp.write("c.json", doc.dump());
  const RunResult r = run_ddtune(tmp, "pareto " + quoted(cfg) + " --no-plots --quiet --out " + quoted(tmp.path / "p"));
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json pareto = json::parse(slurp(tmp.path / "p" / "pareto.json"));
  check_valid("pareto.schema.json", pareto);
  check_provenance(pareto, "pareto", true);
  CHECK(pareto.at("provenance").at("seed") == 6);
  // An objective's value is a number keyed by its name; any other key is unlisted.
  json extra = pareto;
  extra["front"][0]["unlisted"] = "x";
  CHECK_FALSE(schema_errors("pareto.schema.json", extra).empty());
  extra = pareto;
  extra["marked"]["knee"].erase("cost");
  CHECK_FALSE(schema_errors("pareto.schema.json", extra).empty());
}

TEST_CASE("schema: the tracked results/ files validate against their schemas") {
  // What `ddtune reproduce` wrote into the repository: its comparison and own
  // robot's tuning.json have no measured times (kept out of tracked files).
  const fs::path results = fs::path(DDTUNE_SOURCE_DIR) / "results";
  const std::vector<std::pair<std::string, std::string>> files = {
      {"comparison.json", "comparison.schema.json"},
      {"own_robot/tuning.json", "tuning.schema.json"},
      {"deployed/tuning.json", "tuning.schema.json"},
      {"deployed/tuned_config.json", "config.schema.json"},
      {"calibration.json", "calibration.schema.json"},
      {"controllers.json", "controllers.schema.json"},
      {"paper_experiments.json", "paper_experiments.schema.json"},
      {"sensitivity.json", "sensitivity.schema.json"},
      {"staircase.json", "staircase.schema.json"},
      {"fixed_target/metrics.json", "metrics.schema.json"},
      {"sine/metrics.json", "metrics.schema.json"},
      {"zigzag/metrics.json", "metrics.schema.json"},
      {"own_robot/tuned_config.json", "config.schema.json"},
      {"controllers/nlpid_tuned_config.json", "config.schema.json"},
  };
  for (const auto& entry : files) {
    const std::string& file = entry.first;  // not a structured binding: clang 14 cannot capture those in CAPTURE
    const std::string& schema = entry.second;
    CAPTURE(file);
    REQUIRE(fs::exists(results / file));
    const json doc = json::parse(slurp(results / file));
    check_valid(schema, doc);
    if (file.find("tuned_config") == std::string::npos) CHECK(doc.contains("provenance"));
    for (const char* key : {"wall_time_s", "wall_to_best_s"}) CHECK(doc.dump().find(key) == std::string::npos);
  }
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
      {"controllers.json", {{"controllers", json::array()}, {"best", "nlpid"}, {"problem", json::object()}},
       "this is a controller comparison (controllers.json); pass one of its controllers/LAW_tuned_config.json"},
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

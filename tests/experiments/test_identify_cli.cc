// `ddtune identify` as a user runs it: a `simulate` trajectory.csv is a log,
// the outputs validate against docs/identification.schema.json, the
// identified robot file is ready for the other commands; bad input exits 2
// with one line naming the file and line, and writes nothing.
#include <doctest/doctest.h>

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/process.h"
#include "tests/support/schema.h"

using namespace ddtune::test;
using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> identification_schema_errors(const json& doc) {
  const SchemaValidator v(json::parse(slurp(fs::path(DDTUNE_SOURCE_DIR) / "docs" / "identification.schema.json")), true);
  return v.validate(doc);
}

/// A 12 s run of the paper's robot on a zigzag under the default deployment,
/// logged every controller period (5 ms), and a guess with I_body, K_t and R_a off.
void make_log_and_guess(const TempDir& tmp) {
  const json run = {{"base", "paper"},
                    {"simulation", {{"dt", 0.001}, {"duration", 12}, {"output_every", 5}}},
                    {"controller", {{"K1", 10.0}, {"K2", 10.0}, {"K3", 10.0}, {"K4", 1.0}, {"KP_tau", 0.1}, {"KI_tau", 2.0}}},
                    {"target",
                     {{"type", "zigzag"}, {"seed", 3}, {"segments", 6}, {"segment_length", {1.5, 3}}, {"turn", {0.5, 1.3}},
                      {"speed", 1.2}}}};
  const fs::path cfg = tmp.write("run.json", run.dump());
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --no-plots --out " + quoted(tmp.path / "sim"));
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json guess = {{"base", "paper"},
                      {"robot", {{"I_body", 1.0}}},
                      {"motor", {{"K_t", 0.15}, {"K_b", 0.15}, {"R_a", 0.9}}}};
  tmp.write("guess.json", guess.dump());
}

}  // namespace

TEST_CASE("identify: a simulate trajectory is a log; the outputs validate; the identified robot runs") {
  TempDir tmp("identify_cli");
  make_log_and_guess(tmp);
  const std::string log = quoted(tmp.path / "sim" / "trajectory.csv");
  const RunResult r = run_ddtune(tmp, "identify " + log + " --robot " + quoted(tmp.path / "guess.json") +
                                          " --starts 2 --out " + quoted(tmp.path / "id"));
  INFO(r.err);
  REQUIRE(r.status == 0);
  const json j = json::parse(slurp(tmp.path / "id" / "identification.json"));
  const auto errors = identification_schema_errors(j);
  INFO(joined_errors(errors));
  CHECK(errors.empty());
  CHECK(j.at("converged") == true);
  CHECK(j.at("provenance").at("output") == "identification");
  // The log is exact: the estimates are the paper robot's.
  CHECK(j.at("estimates").at("I_body").at("value").get<double>() == doctest::Approx(0.732).epsilon(1e-4));
  CHECK(j.at("estimates").at("K_t").at("value").get<double>() == doctest::Approx(0.12939).epsilon(1e-6));
  CHECK(j.at("estimates").at("R_a").at("value").get<double>() == doctest::Approx(1.01).epsilon(1e-6));
  CHECK_FALSE(j.at("estimates").contains("I_wheel_diam"));  // not free by default: only I_body + 2 I_wheel_diam matters
  CHECK(j.at("estimates").at("I_body").at("note").get<std::string>().find("I_wheel_diam") != std::string::npos);
  CHECK(j.at("warnings").empty());
  CHECK(fs::exists(tmp.path / "id" / "identification.png"));
  CHECK(fs::exists(tmp.path / "id" / "identification_residuals.png"));
  // identified_robot.json is a robot file: simulate runs it.
  const RunResult s = run_ddtune(tmp, "simulate " + quoted(tmp.path / "id" / "identified_robot.json") +
                                          " --no-plots --out " + quoted(tmp.path / "sim2"));
  INFO(s.err);
  CHECK(s.status == 0);
  const json robot = json::parse(slurp(tmp.path / "id" / "identified_robot.json"));
  CHECK(robot.at("motor").at("K_b").get<double>() == doctest::Approx(0.12939).epsilon(1e-6));
  // tune --robust takes its robot samples from the fit.
  const RunResult t = run_ddtune(tmp, "tune " + quoted(tmp.path / "id" / "identified_robot.json") +
                                          " --robust --uncertainty-from " + quoted(tmp.path / "id" / "identification.json") +
                                          " --robust-samples 2 --budget 120 --no-plots --quiet --out " +
                                          quoted(tmp.path / "tuned"));
  INFO(t.err);
  REQUIRE(t.status <= 1);  // 1: some requirement fails on this short budget; the samples are what is checked
  CHECK(t.err.find("robot uncertainty from") != std::string::npos);
  const json tuning = json::parse(slurp(tmp.path / "tuned" / "tuning.json"));
  const json& unc = tuning.at("robust").at("uncertain");
  auto spread_of = [&](const std::string& n) {
    for (const json& u : unc)
      if (u.at("name") == n) return u.at("spread").get<double>();
    return -1.0;
  };
  const json& ib = j.at("estimates").at("I_body");
  CHECK(spread_of("I_body") == doctest::Approx(std::max(1e-4, ib.at("relative_standard_error").get<double>())));
  CHECK(spread_of("K_b") == spread_of("K_t"));
  CHECK(spread_of("m_body") == doctest::Approx(0.1));  // not fitted: the default
  CHECK(spread_of("I_wheel_diam") == -1.0);             // not a robot-sample parameter
  CHECK(tuning.at("robust").at("uncertainty_from").get<std::string>().find("identification.json") != std::string::npos);
  // The same run gives the same bytes.
  const RunResult again = run_ddtune(tmp, "identify " + log + " --robot " + quoted(tmp.path / "guess.json") +
                                              " --starts 2 --no-plots --quiet --out " + quoted(tmp.path / "id2"));
  REQUIRE(again.status == 0);
  CHECK(slurp(tmp.path / "id2" / "identification.json") == slurp(tmp.path / "id" / "identification.json"));
}

TEST_CASE("identify: bad input exits 2 with one line naming the file and the line, and writes nothing") {
  TempDir tmp("identify_bad");
  const json guess = {{"base", "paper"}};
  const fs::path g = tmp.write("guess.json", guess.dump());
  std::string good = "t,V_r,V_l,x,v\n";
  for (int k = 0; k < 20; ++k) good += std::to_string(0.01 * k) + ",1,1,0,0\n";
  struct Case {
    std::string name, text, expect;
  };
  std::string nan_row = good, back = good, over = good;
  nan_row.replace(nan_row.find("0.050000,1,1,0,0"), 16, "0.050000,1,nan,0,0");
  back.replace(back.find("0.050000"), 8, "0.001000");
  over.replace(over.find("0.050000,1,1"), 12, "0.050000,99,1");
  const Case cases[] = {
      {"nan", nan_row, ":7: column 3: 'nan' is not a finite number"},
      {"back", back, ":7: t = 0.001 does not increase"},
      {"over", over, ":7: V_r = 99 V is beyond the motor's V_max of 12 V"},
      {"nocol", "t,V_r,x\n0,1,0\n", ":1: the required column 'V_l' is missing"},
      {"unknown", "t,V_r,V_l,x,bogus\n0,1,1,0,0\n", ":1: unknown column 'bogus'"},
      {"nosignal", "t,V_r,V_l\n0,1,1\n0.1,1,1\n", ":1: no measured signal"},
  };
  for (const Case& c : cases) {
    CAPTURE(c.name);
    const fs::path log = tmp.write(c.name + ".csv", c.text);
    const fs::path out = tmp.path / ("out_" + c.name);
    const RunResult r = run_ddtune(tmp, "identify " + quoted(log) + " --robot " + quoted(g) + " --out " + quoted(out));
    CHECK(r.status == 2);
    CHECK(r.err.find(c.expect) != std::string::npos);
    CHECK(r.err.find(log.string()) != std::string::npos);
    CHECK(std::count(r.err.begin(), r.err.end(), '\n') == 1);
    CHECK_FALSE(fs::exists(out));
  }
  // tune --uncertainty-from: only with --robust, and only an identification.json.
  const fs::path notid = tmp.write("notid.json", "{\"estimates\": {}}");
  const RunResult u1 = run_ddtune(tmp, "tune " + quoted(g) + " --uncertainty-from " + quoted(notid) + " --out " +
                                           quoted(tmp.path / "out_u1"));
  CHECK(u1.status == 2);
  CHECK(u1.err.find("--uncertainty-from: needs --robust") != std::string::npos);
  const RunResult u2 = run_ddtune(tmp, "tune " + quoted(g) + " --robust --uncertainty-from " + quoted(notid) +
                                           " --out " + quoted(tmp.path / "out_u2"));
  CHECK(u2.status == 2);
  CHECK(u2.err.find("/provenance/output: not an identification.json") != std::string::npos);
  CHECK_FALSE(fs::exists(tmp.path / "out_u1"));
  CHECK_FALSE(fs::exists(tmp.path / "out_u2"));
  const fs::path log = tmp.write("good.csv", good);
  const RunResult f = run_ddtune(tmp, "identify " + quoted(log) + " --robot " + quoted(g) + " --free I_body,mass --out " +
                                          quoted(tmp.path / "out_free"));
  CHECK(f.status == 2);
  CHECK(f.err.find("--free: unknown parameter 'mass'") != std::string::npos);
  CHECK_FALSE(fs::exists(tmp.path / "out_free"));
}

TEST_CASE("identify --design: an excitation within the bounds, its predicted errors, validated; bad input exits 2") {
  TempDir tmp("identify_design");
  const fs::path robot = tmp.write("robot.json", json({{"base", "paper"}}).dump());
  const std::string args = "identify --design " + quoted(robot) + " --seconds 10 --candidates 4 --max-speed 1.5 --out ";
  const RunResult r = run_ddtune(tmp, args + quoted(tmp.path / "d"));
  INFO(r.err);
  REQUIRE(r.status == 0);
  CHECK(r.err.find("identify: predicted I_body") != std::string::npos);
  const json d = json::parse(slurp(tmp.path / "d" / "design.json"));
  const SchemaValidator v(json::parse(slurp(fs::path(DDTUNE_SOURCE_DIR) / "docs" / "design.schema.json")), true);
  const auto errors = v.validate(d);
  INFO(joined_errors(errors));
  CHECK(errors.empty());
  CHECK(d.at("provenance").at("output") == "identification_design");
  CHECK(d.at("predicted").at("I_body").at("standard_error").is_number());
  CHECK(d.at("predicted").at("K_t").at("identifiable") == true);
  CHECK(d.at("peak_speed").get<double>() < 1.2 * 1.5);  // the bound is on the speed the held voltages drive toward
  // excitation.csv: t, V_r, V_l at 100 Hz, within V_max; a log with those
  // voltages is what identify reads.
  const std::string csv = slurp(tmp.path / "d" / "excitation.csv");
  CHECK(csv.rfind("t,V_r,V_l\n", 0) == 0);
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 1 + 1001);
  CHECK(fs::exists(tmp.path / "d" / "excitation.png"));
  // The same bytes again.
  const RunResult again = run_ddtune(tmp, args + quoted(tmp.path / "d2") + " --no-plots --quiet");
  REQUIRE(again.status == 0);
  CHECK(slurp(tmp.path / "d2" / "design.json") == slurp(tmp.path / "d" / "design.json"));
  // Bad input.
  const RunResult both = run_ddtune(tmp, "identify x.csv --design " + quoted(robot) + " --out " + quoted(tmp.path / "b1"));
  CHECK(both.status == 2);
  CHECK(both.err.find("not both") != std::string::npos);
  const RunResult sig = run_ddtune(tmp, "identify --design " + quoted(robot) + " --signals x,speed --out " +
                                            quoted(tmp.path / "b2"));
  CHECK(sig.status == 2);
  CHECK(sig.err.find("--signals: unknown signal 'speed'") != std::string::npos);
  const RunResult none = run_ddtune(tmp, "identify --out " + quoted(tmp.path / "b3"));
  CHECK(none.status == 2);
  CHECK(none.err.find("a LOG.csv to fit") != std::string::npos);
  for (const char* b : {"b1", "b2", "b3"}) CHECK_FALSE(fs::exists(tmp.path / b));
}

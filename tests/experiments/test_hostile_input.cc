// Hostile input (review issue 8): text that reaches gnuplot scripts, shell
// commands and file names; input files that are huge, deep, not regular or
// slow to check; runs that cannot finish; non-finite results; misleading
// messages. Bad input must give exit status 2 with one line naming the field,
// file or option, and leave no output file.
#include <doctest/doctest.h>

#include <sys/stat.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <limits>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/config/run_limits.h"
#include "experiments/config/safe_text.h"
#include "experiments/config/tuning_config.h"
#include "experiments/deploy/c_export.h"
#include "tests/support/program.h"

namespace {

using namespace ddtune;
using namespace ddtune::test::program;

const char* const kInjection = "x'; system 'touch PWNED'; print '";

/// A small, fast tuning configuration: one 2 s scenario, three free gains.
json small_tuning_doc(const std::string& scenario_name = "step") {
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.0025}, {"duration", 2.0}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  doc["tuning"] = {{"scenarios",
                    {{{"name", scenario_name},
                      {"simulation", {{"dt", 0.0025}, {"duration", 2.0}}},
                      {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                      {"terms", {{"rms_error", 1}}}}}},
                   {"free", {"K3", "KP_tau", "KI_tau"}},
                   {"budget", 8},
                   {"methods", {"LN_BOBYQA"}}};
  return doc;
}

/// True if a file named PWNED exists anywhere below `dir`.
bool pwned_below(const fs::path& dir) {
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.path().filename() == "PWNED") return true;
  return false;
}

}  // namespace

// ------------------------------------------------------------------ 1. text into scripts, shells and file names

TEST_CASE("safe text: gnuplot strings double quotes and refuse control characters") {
  CHECK(gp_string("it's") == "'it''s'");
  CHECK(gp_string(kInjection) == "'x''; system ''touch PWNED''; print '''");
  CHECK(gp_string("`touch P` @x \"q\"") == "'`touch P` @x \"q\"'");
  CHECK_THROWS_AS(gp_string("two\nlines"), std::invalid_argument);
  CHECK_THROWS_AS(gp_string("a\rb"), std::invalid_argument);
  CHECK_THROWS_AS(gp_string(std::string("a\0b", 3)), std::invalid_argument);
  CHECK(shell_quote("a'b $(x)") == "'a'\\''b $(x)'");
}

TEST_CASE("safe text: names that become file names") {
  for (const char* ok : {"a", "fixed_target", "step-2.5", "A.b_c-9"}) CHECK(is_safe_name(ok));
  for (const std::string& bad : {std::string(), std::string("."), std::string(".."), std::string(".hidden"),
                                std::string("a/b"), std::string("../up"), std::string("sp ace"), std::string("tab\t"),
                                std::string("new\nline"), std::string("it's"), std::string("caf\xc3\xa9"),
                                std::string(65, 'a')})
    CHECK_MESSAGE(!is_safe_name(bad), bad);
  CHECK(is_safe_name(std::string(64, 'a')));
}

TEST_CASE("cli: a hostile tuning scenario name is refused at its pointer and runs nothing") {
  TempDir tmp("hostile_scenario_name");
  for (const std::string& name : {std::string(kInjection), std::string("a/b"), std::string("../up"),
                                 std::string(".hidden"), std::string(""), std::string(65, 'n'),
                                 std::string("new\nline")}) {
    CAPTURE(name);
    const fs::path cfg = tmp.write("cfg.json", small_tuning_doc(name).dump());
    const fs::path out = tmp.path / "out";
    for (const char* cmd : {"compare", "tune", "staircase", "sensitivity"}) {
      CAPTURE(cmd);
      const RunResult r = run_ddtune(tmp, "cd " + quoted(tmp.path) + " &&",
                                     std::string(cmd) + " " + quoted(cfg) + " --out " + quoted(out));
      check_bad_input(r, "error: /tuning/scenarios/0/name: ", out);
      CHECK(!pwned_below(tmp.path));
    }
  }
}

TEST_CASE("tuning config: two scenarios of one name are refused") {
  json doc = small_tuning_doc("same");
  doc["tuning"]["scenarios"].push_back(doc["tuning"]["scenarios"][0]);
  std::string where = "(accepted)";
  try {
    parse_tuning(tuning_config_from(doc, "."));
  } catch (const ConfigError& e) {
    where = e.where();
  }
  CHECK(where == "/tuning/scenarios/1/name");
}

TEST_CASE("cli: compare with hostile text in the description and --out draws its figures and runs nothing") {
  TempDir tmp("hostile_compare_text");
  json doc = small_tuning_doc("step");
  doc["description"] = std::string(kInjection) + " `touch PWNED` $(touch PWNED) \"; touch PWNED; \"";
  doc["tuning"]["description"] = doc["description"];
  const fs::path cfg = tmp.write("cfg.json", doc.dump());
  const fs::path out = tmp.path / "o'$(touch PWNED)'`touch PWNED`";
  const RunResult r = run_ddtune(tmp, "cd " + quoted(tmp.path) + " &&",
                                 "compare " + ddtune::shell_quote(cfg.string()) + " --out " +
                                     ddtune::shell_quote(out.string()));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  CHECK(!pwned_below(tmp.path));
  CHECK(fs::exists(out / "comparison.json"));
  CHECK(fs::exists(out / "comparison_convergence.gp"));
  // With gnuplot installed, the scripts (quoted titles, paths) must draw.
  if (std::system("gnuplot --version >/dev/null 2>&1") == 0) {
    CHECK(fs::exists(out / "comparison_convergence.png"));
    CHECK(fs::exists(out / "comparison_responses.png"));
  }
}

// ------------------------------------------------------------------ 2, 3, 6. reading JSON input

namespace {

std::string nested_arrays(std::size_t depth) { return std::string(depth, '[') + std::string(depth, ']'); }

std::string nested_objects(std::size_t depth) {
  std::string s;
  for (std::size_t i = 0; i < depth; ++i) s += "{\"a\":";
  s += "1";
  return s + std::string(depth, '}');
}

std::string error_of_text(const std::string& text) {
  try {
    (void)parse_json_text(text, "t.json");
  } catch (const ConfigError& e) {
    return e.where() + ": " + e.message();
  }
  return "accepted";
}

const char* const kTooDeep = "arrays and objects nest deeper than 64 levels";

}  // namespace

TEST_CASE("json input: nesting is limited to 64 levels, checked while parsing") {
  CHECK(error_of_text(nested_arrays(64)) == "accepted");
  CHECK(error_of_text(nested_objects(64)) == "accepted");
  CHECK(error_of_text(nested_arrays(65)) == std::string("t.json: ") + kTooDeep);
  CHECK(error_of_text(nested_objects(65)) == std::string("t.json: ") + kTooDeep);
  // A million levels is refused at level 65: nothing deeper is built or copied.
  CHECK(error_of_text(nested_arrays(1000000)) == std::string("t.json: ") + kTooDeep);
  CHECK(error_of_text(nested_objects(60000)) == std::string("t.json: ") + kTooDeep);
}

TEST_CASE("json input: 200 000 keys in one object, and a duplicate among them at its pointer") {
  // The duplicate check costs n log n (a map lookup per key): this input took
  // 100 s with the former linear search per key.
  std::string text = "{\"a\": {";
  for (int i = 0; i < 200000; ++i) text += (i ? ",\"k" : "\"k") + std::to_string(i) + "\":" + std::to_string(i);
  const nlohmann::json j = parse_json_text(text + "}}", "keys");
  REQUIRE(j.at("a").size() == 200000);
  CHECK(j.at("a").at("k199999") == 199999);
  CHECK(error_of_text(text + ",\"k123456\":0}}") == "/a/k123456: key written twice in one object");
}

TEST_CASE("json input: a number too large for a double names the file, line and column") {
  CHECK(error_of_text("{\n  \"a\": 1e999\n}") == "t.json: number out of range at line 2, column 12");
  CHECK(error_of_text("[-1e400]") == "t.json: number out of range at line 1, column 7");
  CHECK(error_of_text("{\"a\": 1,}").rfind("t.json: malformed JSON: parse error at line 1, column 9: ", 0) == 0);
}

TEST_CASE("cli: deeply nested input is refused by every command and every file it reads") {
  TempDir tmp("hostile_deep");
  const fs::path objects = tmp.write("objects.json", nested_objects(60000));
  const fs::path arrays = tmp.write("arrays.json", nested_arrays(1000000));
  const fs::path base = tmp.write("base.json", R"({"base": "objects.json"})");
  const fs::path good = tmp.write("good.json", small_tuning_doc().dump());
  const fs::path out = tmp.path / "out";
  for (const fs::path& deep : {objects, arrays}) {
    for (const char* cmd : {"simulate", "tune", "compare", "staircase", "sensitivity"}) {
      CAPTURE(cmd);
      check_bad_input(run_ddtune(tmp, std::string(cmd) + " " + quoted(deep) + " --out " + quoted(out)),
                      "error: " + deep.string() + ": " + kTooDeep + "\n", out);
    }
    check_bad_input(run_ddtune(tmp, "bench --config " + quoted(deep)), "error: " + deep.string() + ": " + kTooDeep, out);
    check_bad_input(run_ddtune(tmp, "sensitivity " + quoted(good) + " --gains " + quoted(deep) + " --out " + quoted(out)),
                    "error: " + deep.string() + ": " + kTooDeep, out);
  }
  check_bad_input(run_ddtune(tmp, "simulate " + quoted(base) + " --out " + quoted(out)),
                  "error: " + objects.string() + ": " + kTooDeep, out);
}

TEST_CASE("cli: input files must be regular files of at most 16 MiB, and nothing blocks on them") {
  TempDir tmp("hostile_files");
  const fs::path out = tmp.path / "out";
  const fs::path dir = tmp.path / "folder.json";
  fs::create_directories(dir);
  const fs::path fifo = tmp.path / "fifo.json";
  REQUIRE(::mkfifo(fifo.c_str(), 0600) == 0);
  const fs::path big = tmp.write("big.json", "{}");
  fs::resize_file(big, (std::size_t{16} << 20) + 1);
  const fs::path missing = tmp.path / "missing.json";
  const fs::path good = tmp.write("good.json", small_tuning_doc().dump());
  const std::vector<std::pair<fs::path, std::string>> cases = {
      {dir, "is a directory"},
      {fifo, "not a regular file"},
      {"/dev/zero", "not a regular file"},
      {big, "larger than 16 MiB, the limit of input files"},
      {missing, "cannot open file: No such file or directory"}};
  for (const auto& c : cases) {
    const fs::path& file = c.first;  // not a structured binding: CAPTURE's lambda captures it
    const std::string& what = c.second;
    CAPTURE(file);
    const std::string expected = "error: " + file.string() + ": " + what + "\n";
    // `timeout`: a read that blocks (a FIFO without writer) fails the test instead of hanging it.
    const std::string env = "timeout 60";
    check_bad_input(run_ddtune(tmp, env, "simulate " + quoted(file) + " --out " + quoted(out)), expected, out);
    check_bad_input(run_ddtune(tmp, env, "tune " + quoted(file) + " --out " + quoted(out)), expected, out);
    check_bad_input(run_ddtune(tmp, env, "bench --config " + quoted(file)), expected, out);
    check_bad_input(run_ddtune(tmp, env, "sensitivity " + quoted(good) + " --gains " + quoted(file) + " --out " + quoted(out)),
                    expected, out);
    const fs::path with_base = tmp.write("with_base.json", json{{"base", file.string()}}.dump());
    if (file.extension() == ".json")
      check_bad_input(run_ddtune(tmp, env, "simulate " + quoted(with_base) + " --out " + quoted(out)), expected, out);
  }
  // Exactly 16 MiB is read (and then judged on its content).
  std::string padded = "{}";
  padded.resize(std::size_t{16} << 20, ' ');
  const fs::path limit = tmp.write("limit.json", padded);
  check_bad_input(run_ddtune(tmp, "simulate " + quoted(limit) + " --out " + quoted(out)), "error: /robot: required key is missing", out);
}

TEST_CASE("cli: errors inside a --gains file name the file") {
  TempDir tmp("hostile_gains_file");
  const fs::path good = tmp.write("good.json", small_tuning_doc().dump());
  const fs::path gains = tmp.write("tuning.json", R"({"gains": {"K1": "0.1"}})");
  const fs::path out = tmp.path / "out";
  check_bad_input(run_ddtune(tmp, "sensitivity " + quoted(good) + " --gains " + quoted(gains) + " --out " + quoted(out)),
                  "error: " + gains.string() + ": /gains/K1: must be a number, not a string\n", out);
  const fs::path none = tmp.write("none.json", R"({"cost": 1})");
  check_bad_input(run_ddtune(tmp, "sensitivity " + quoted(good) + " --gains " + quoted(none) + " --out " + quoted(out)),
                  "error: " + none.string() + ": /gains: required key is missing\n", out);
}

// ------------------------------------------------------------------ issue 23: degenerate values accepted

namespace {

/// A paper run of 2 s at dt 1 ms with `patch` merged over it (RFC 7386).
json degenerate_doc(const json& patch = json::object()) {
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.001}, {"duration", 2.0}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  doc.merge_patch(patch);
  return doc;
}

/// "where: message" of parse_config on `doc`, or "accepted".
std::string degenerate_error_of(const json& doc) {
  try {
    (void)parse_config(resolve_base(doc, "."));
  } catch (const ConfigError& e) {
    return e.where() + ": " + e.message();
  }
  return "accepted";
}

/// The pointer of degenerate_error_of, or "accepted".
std::string degenerate_where_of(const json& doc) {
  const std::string e = degenerate_error_of(doc);
  return e == "accepted" ? e : e.substr(0, e.find(": "));
}

struct DegenerateMinimum {
  const char* section;
  const char* name;
  double min;
};

// The minimums of core/params.cc (their field descriptions say so).
const DegenerateMinimum kDegenerateMinimums[] = {
    {"robot", "m_body", 1e-4}, {"robot", "m_wheel", 1e-6}, {"robot", "wheel_radius", 1e-4},
    {"robot", "half_track", 1e-4}, {"robot", "gear_ratio", 0.01}, {"motor", "R_a", 1e-4},
    {"motor", "K_b", 1e-6}, {"motor", "K_t", 1e-6}, {"motor", "V_max", 1e-3}};

}  // namespace

TEST_CASE("issue 23: tiny positive robot and motor parameters are refused at their field") {
  for (const DegenerateMinimum& m : kDegenerateMinimums) {
    const std::string pointer = std::string("/") + m.section + "/" + m.name;
    CAPTURE(pointer);
    for (double x : {5e-324, 1e-300, m.min * (1 - 1e-12)}) {
      CAPTURE(x);
      const std::string err = degenerate_error_of(degenerate_doc({{m.section, {{m.name, x}}}}));
      CHECK(err.rfind(pointer + ": must be at least ", 0) == 0);
      CHECK(err.find("makes the model degenerate") != std::string::npos);
    }
    CHECK(degenerate_error_of(degenerate_doc({{m.section, {{m.name, m.min}}}})) == "accepted");
  }
  CHECK(degenerate_error_of(degenerate_doc({{"motor", {{"V_max", 5e-324}}}})) ==
        "/motor/V_max: must be at least 1e-3 V (a smaller value is no real robot's and makes the model degenerate)");
  // Extreme values whose combination still overflows the robot's limits: refused at /robot.
  CHECK(degenerate_where_of(degenerate_doc({{"robot", {{"wheel_radius", 1e300}}}})) == "/robot");
}

TEST_CASE("cli: a denormal V_max is refused by tune, simulate and export, nothing written") {
  TempDir tmp("degenerate_vmax");
  json doc = small_tuning_doc();
  doc["motor"] = {{"V_max", 5e-324}};
  const fs::path cfg = tmp.write("cfg.json", doc.dump());
  const fs::path out = tmp.path / "out";
  for (const char* cmd : {"tune", "simulate", "export"}) {
    CAPTURE(cmd);
    check_bad_input(run_ddtune(tmp, std::string(cmd) + " " + quoted(cfg) + " --no-plots --out " + quoted(out)),
                    "error: /motor/V_max: must be at least 1e-3 V", out);
  }
}

TEST_CASE("export: no code or parameter file holds a non-finite number") {
  ControllerExport e;
  e.gains = {0.5, 2, 0.8, 0.3, 6, 1.5};
  e.version = "0.1.0";
  e.date = "2026-01-02";
  CHECK_NOTHROW(generate_c_controller(e));
  const double nan = std::numeric_limits<double>::quiet_NaN(), inf = std::numeric_limits<double>::infinity();
  for (double bad : {nan, inf, -inf}) {
    CAPTURE(bad);
    ControllerExport v = e;
    v.V_max = bad;
    std::string what;
    try {
      (void)generate_c_controller(v);
    } catch (const std::invalid_argument& ex) {
      what = ex.what();
    }
    CHECK(what == "export: V_max is not a finite number; no code or parameter file is written");
    CHECK_THROWS_AS(ros2_params_yaml(v, "node"), std::invalid_argument);
    ControllerExport g = e;
    g.gains.KI_tau = bad;
    CHECK_THROWS_AS(generate_c_controller(g), std::invalid_argument);
    CHECK_THROWS_AS(ros2_params_yaml(g, "node"), std::invalid_argument);
  }
  ControllerExport big = e;  // finite gains whose product K1 K2 overflows
  big.gains.K1 = 1e200;
  big.gains.K2 = 1e200;
  CHECK_THROWS_AS(generate_c_controller(big), std::invalid_argument);
}

TEST_CASE("issue 23: the metrics window holds at least 10 steps") {
  // duration 2 s, dt 1 ms: metrics.from at most 1.99 s.
  for (double from : {2.0 - 0.0005, 2.0 - 0.001, 2.0 - 0.009, 2.0, 3.0}) {
    CAPTURE(from);
    CHECK(degenerate_error_of(degenerate_doc({{"metrics", {{"from", from}}}})) ==
          "/metrics/from: must be at most simulation.duration - 10 simulation.dt (the metrics window must hold at "
          "least 10 steps)");
  }
  for (double from : {0.0, 1.0, 1.99})
    CHECK(degenerate_error_of(degenerate_doc({{"metrics", {{"from", from}}}})) == "accepted");
  TempDir tmp("degenerate_metrics_from");
  const fs::path cfg = tmp.write("cfg.json", degenerate_doc({{"metrics", {{"from", 1.9995}}}}).dump());
  const fs::path out = tmp.path / "out";
  check_bad_input(run_ddtune(tmp, "simulate " + quoted(cfg) + " --no-plots --out " + quoted(out)),
                  "error: /metrics/from: must be at most simulation.duration - 10 simulation.dt", out);
}

TEST_CASE("issue 23: dt is at most duration / 10, whatever the rounding") {
  const auto ideal = [](double dt, double duration) {
    return degenerate_doc({{"deployment", "ideal"}, {"simulation", {{"dt", dt}, {"duration", duration}}}});
  };
  CHECK(degenerate_where_of(ideal(0.1, 1.0)) == "accepted");
  CHECK(degenerate_where_of(ideal(0.001, 0.01)) == "accepted");  // 0.01 / 0.001 is 10 within rounding
  // Longer than the duration / 10 (formerly 1.4 s ran one 1.4 s step, 2.1 s was refused): all refused alike.
  for (double dt : {0.1001, 0.11, 0.5, 1.0, 1.4, 1.6, 2.1, 1e300}) {
    CAPTURE(dt);
    CHECK(degenerate_error_of(ideal(dt, 1.0)) ==
          "/simulation/dt: must be at most simulation.duration / 10 (a run of at least 10 steps)");
  }
  TempDir tmp("degenerate_dt");
  const fs::path cfg = tmp.write("cfg.json", ideal(1.4, 1.0).dump());
  const fs::path out = tmp.path / "out";
  check_bad_input(run_ddtune(tmp, "simulate " + quoted(cfg) + " --no-plots --out " + quoted(out)),
                  "error: /simulation/dt: must be at most simulation.duration / 10", out);
}

TEST_CASE("json input: nothing but whitespace after the document, and no NUL byte anywhere") {
  CHECK(error_of_text("{} \n\t\r ") == "accepted");
  CHECK(error_of_text(std::string("{}\0garbage", 10)) ==
        "t.json: trailing content after the JSON document: a NUL byte at line 1, column 2 (JSON text holds none)");
  CHECK(error_of_text(std::string("{\"a\": 1}\n\0", 10)) ==
        "t.json: trailing content after the JSON document: a NUL byte at line 2, column 0 (JSON text holds none)");
  CHECK(error_of_text(std::string("{\"a\": 1\0}", 9)) == "t.json: a NUL byte at line 1, column 7 (JSON text holds none)");
  CHECK(error_of_text(std::string("{\"a\0\": 1}", 9)) == "t.json: a NUL byte at line 1, column 3 (JSON text holds none)");
  CHECK(error_of_text("{} x").rfind("t.json: malformed JSON: parse error at line 1, column 4: ", 0) == 0);
  CHECK(error_of_text("{} {}").rfind("t.json: malformed JSON: parse error at line 1, column 4: ", 0) == 0);
  TempDir tmp("hostile_nul");
  const fs::path cfg = tmp.write("cfg.json", small_tuning_doc().dump() + std::string("\0\0rm -rf", 9));
  const fs::path out = tmp.path / "out";
  check_bad_input(run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out)),
                  "error: " + cfg.string() + ": trailing content after the JSON document: a NUL byte at line 1, column ",
                  out);
  check_bad_input(run_ddtune(tmp, "bench --config " + quoted(cfg)), "error: " + cfg.string() + ": trailing content", out);
}

TEST_CASE("safe text: printable escapes control characters and is idempotent") {
  CHECK(printable("plain /robot/m_body ~0 \\ caf\xc3\xa9") == "plain /robot/m_body ~0 \\ caf\xc3\xa9");
  CHECK(printable("a\nb\rc\td") == "a\\nb\\rc\\td");
  CHECK(printable("\x1b[31mred") == "\\u001b[31mred");
  CHECK(printable(std::string("a\0b\x7f", 4)) == "a\\u0000b\\u007f");
  CHECK(printable("\xc2\x9b" "2J") == "\\u009b2J");          // C1 CSI
  CHECK(printable("x\xe2\x80\xaey") == "x\\u202ey");         // right-to-left override
  CHECK(printable("\xff\xc3") == "\\xff\\xc3");              // not UTF-8
  CHECK(printable("\xed\xa0\x80") == "\\xed\\xa0\\x80");     // a surrogate is not UTF-8
  for (const std::string& t : {std::string("\x1b\n\\u001b"), std::string("\xff\xc2\x9b")})
    CHECK(printable(printable(t)) == printable(t));
}

TEST_CASE("cli: keys, values and file names with control characters are quoted printable, on one line") {
  // A key holding ESC and a newline: unknown, written twice, or a nested object under it.
  json bad_key = degenerate_doc();
  bad_key["robot"] = {{"\x1b[2J\x1b[31mowned\nerror: fake", 1}};
  CHECK(degenerate_error_of(bad_key) == "/robot/\\u001b[2J\\u001b[31mowned\\nerror: fake: unknown key");
  CHECK(error_of_text("{\"a\\n\": 1, \"a\\n\": 2}") == "/a\\n: key written twice in one object");
  json bad_value = degenerate_doc();
  bad_value["target"]["type"] = "\x1b]0;title\x07";
  const std::string value_err = degenerate_error_of(bad_value);
  CHECK(value_err.find("not \"\\u001b]0;title\\u0007\"") != std::string::npos);
  json bad_base = {{"base", "pa\nper\x1b"}};
  CHECK(degenerate_error_of(bad_base).rfind("/base: unknown profile \"pa\\nper\\u001b\"", 0) == 0);

  TempDir tmp("hostile_control_keys");
  const fs::path out = tmp.path / "out";
  json doc = small_tuning_doc();
  doc["controller"] = {{"\x1b[31mK9\n", 1.0}};
  const fs::path cfg = tmp.write("cfg.json", doc.dump());
  for (const char* cmd : {"simulate", "tune"}) {
    CAPTURE(cmd);
    const RunResult r = run_ddtune(tmp, std::string(cmd) + " " + quoted(cfg) + " --out " + quoted(out));
    check_bad_input(r, "error: /controller/\\u001b[31mK9\\n: unknown key\n", out);
    CHECK(r.err.find('\x1b') == std::string::npos);
  }
  // A file name with a newline and an ESC, as a base file that does not exist.
  const fs::path with_base = tmp.write("with_base.json", json{{"base", "mis\nsing\x1b.json"}}.dump());
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(with_base) + " --out " + quoted(out));
  check_bad_input(r, "error: " + tmp.path.string() + "/mis\\nsing\\u001b.json: cannot open file", out);
  CHECK(r.err.find('\x1b') == std::string::npos);
}

TEST_CASE("cli: export --date must be a calendar date; --node-name is always a quoted YAML key") {
  TempDir tmp("hostile_export_text");
  const fs::path cfg = tmp.write("robot.json", json{{"base", "paper"}}.dump());
  const fs::path out = tmp.path / "out";
  const std::string c = quoted(cfg);
  for (const char* date : {"2026-02-31", "2026-02-29", "2100-02-29", "2026-04-31", "2026-06-31", "2026-09-31",
                           "2026-11-31", "2026-01-32", "2026-00-10", "2026-13-01", "1969-12-31", "0000-01-01",
                           "2026-1-01", "2026/01/01"}) {
    CAPTURE(date);
    check_bad_input(run_ddtune(tmp, "export " + c + " --date " + date + " --no-plots --out " + quoted(out)),
                    std::string("error: --date: must be a date YYYY-MM-DD, a calendar date in the years 1970 to 9999, not \"") +
                        date + "\"",
                    out);
  }
  check_bad_input(run_ddtune(tmp, "export " + c + " --date '2026-01-0\x1b' --no-plots --out " + quoted(out)),
                  "error: --date: must be a date YYYY-MM-DD, a calendar date in the years 1970 to 9999, not \"2026-01-0\\u001b\"",
                  out);

  // A leap day and node names that YAML would read as null or a boolean unquoted.
  ControllerExport e;
  e.gains = {0.5, 2, 0.8, 0.3, 6, 1.5};
  for (const char* name : {"null", "Null", "NULL", "true", "True", "false", "FALSE", "yes", "Yes", "no", "No", "on",
                           "On", "Off", "OFF", "y", "n", "ddtune_controller", "/robot1/tracker", "/**"}) {
    CAPTURE(name);
    const std::string y = ros2_params_yaml(e, name);
    CHECK(y.find("\n\"" + std::string(name) + "\":\n  ros__parameters:\n") != std::string::npos);
  }
  const RunResult r = run_ddtune(tmp, "export " + c + " --date 2024-02-29 --node-name null --rate 1000 --rates 1000 "
                                      "--no-plots --out " + quoted(out));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  const std::string yaml = ddtune::test::slurp(out / "ddtune_controller.yaml");
  CHECK(yaml.find("\n\"null\":\n  ros__parameters:\n") != std::string::npos);
  CHECK(yaml.find("on 2024-02-29") != std::string::npos);
}

TEST_CASE("cli: bench --config keeps the run limits") {
  TempDir tmp("hostile_bench_limits");
  const fs::path out = tmp.path / "out";
  json doc = degenerate_doc();
  doc["simulation"]["duration"] = 1e6;  // 1e9 steps: a valid run, too long to run over and over
  const fs::path cfg = tmp.write("long.json", doc.dump());
  const auto t0 = std::chrono::steady_clock::now();
  check_bad_input(run_ddtune(tmp, "timeout 60", "bench --seconds 0.05 --config " + quoted(cfg)),
                  "error: /simulation/duration: round(duration / dt) must be at most 1e7 steps in a scenario that "
                  "bench runs over and over (this one has 1000000000)\n",
                  out);
  CHECK(std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < 10.0);
  doc["simulation"]["duration"] = 1e4;  // 1e7 steps: within the limit
  CHECK_NOTHROW(check_bench_steps(parse_config(resolve_base(doc, ".")).scenario.sim));
  doc["simulation"]["duration"] = 1e4 + 0.001;
  CHECK_THROWS_AS(check_bench_steps(parse_config(resolve_base(doc, ".")).scenario.sim), ConfigError);
}

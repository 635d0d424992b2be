// Hostile input (review issue 8): text that reaches gnuplot scripts, shell
// commands and file names; input files that are huge, deep, not regular or
// slow to check; runs that cannot finish; non-finite results; misleading
// messages. Bad input must give exit status 2 with one line naming the field,
// file or option, and leave no output file.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

#include <sys/stat.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <vector>

#include "experiments/config.h"
#include "experiments/safe_text.h"
#include "experiments/tuning_config.h"
#include "tests/support/process.h"

namespace {

using namespace ddtune;
namespace fs = std::filesystem;
using nlohmann::json;
using ddtune::test::check_bad_input;
using ddtune::test::count_lines;
using ddtune::test::files_in;
using ddtune::test::quoted;
using ddtune::test::run_ddtune;
using ddtune::test::RunResult;
using ddtune::test::TempDir;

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

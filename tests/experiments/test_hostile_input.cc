// Hostile input (review issue 8): text that reaches gnuplot scripts, shell
// commands and file names; input files that are huge, deep, not regular or
// slow to check; runs that cannot finish; non-finite results; misleading
// messages. Bad input must give exit status 2 with one line naming the field,
// file or option, and leave no output file.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <doctest/doctest.h>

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
              {"simulation", {{"dt", 0.002}, {"duration", 2.0}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  doc["tuning"] = {{"scenarios",
                    {{{"name", scenario_name},
                      {"simulation", {{"dt", 0.002}, {"duration", 2.0}}},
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

void check_bad_input(const RunResult& r, const std::string& prefix, const fs::path& out) {
  INFO("stderr was: " << r.err);
  CHECK(r.status == 2);
  CHECK(count_lines(r.err) == 1);
  CHECK(r.err.rfind(prefix, 0) == 0);
  CHECK(files_in(out) == 0);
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

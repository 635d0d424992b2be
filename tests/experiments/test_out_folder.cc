// The --out folder (review issues 6 and 8): a folder that cannot be written is
// found before any computing, with a message naming the option.
#include <doctest/doctest.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "tests/support/program.h"

namespace {

using namespace ddtune::test::program;

/// A configuration whose commands would each compute for minutes.
json slow_doc() {
  json doc = {{"base", "paper"},
              {"simulation", {{"dt", 0.001}, {"duration", 900.0}}},
              {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
  doc["tuning"] = {{"scenarios",
                    {{{"name", "long"},
                      {"simulation", {{"dt", 0.001}, {"duration", 900.0}}},
                      {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                      {"terms", {{"rms_error", 1}}}}}},
                   {"budget", 100000}};
  return doc;
}

RunResult timed(const TempDir& tmp, const std::string& args, double& seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  const RunResult r = run_ddtune(tmp, args);
  seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace

TEST_CASE("cli: a dangling symbolic link as --out says so instead of 'File exists'") {
  TempDir tmp("out_dangling");
  const fs::path cfg = tmp.write("c.json", slow_doc().dump());
  const fs::path link = tmp.path / "link";
  fs::create_symlink(tmp.path / "missing", link);
  for (const fs::path& out : {link, link / "sub"}) {
    double s = 0;
    const RunResult r = timed(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out), s);
    INFO("stderr was: " << r.err);
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.rfind("error: --out: ", 0) == 0);
    CHECK(r.err.find("File exists") == std::string::npos);
    CHECK((r.err.find("symbolic link") != std::string::npos || r.err.find("dangling link") != std::string::npos));
    CHECK(s < 5.0);
  }
  CHECK_FALSE(fs::exists(tmp.path / "missing"));
}

TEST_CASE("cli: an --out where no file can be created is refused by every command before computing") {
  // /proc/self is a folder in which nobody, root included, can create a file;
  // /proc/self/sub cannot be created. (chmod would not stop root.)
  TempDir tmp("out_unwritable");
  const fs::path cfg = tmp.write("c.json", slow_doc().dump());
  for (const std::string out : {"/proc/self", "/proc/self/sub"}) {
    for (const std::string cmd : {"simulate", "tune", "compare", "staircase", "sensitivity", "pareto"}) {
      double s = 0;
      const RunResult r = timed(tmp, cmd + " " + quoted(cfg) + " --out " + out, s);
      INFO(cmd << " " << out << ": stderr was: " << r.err);
      CHECK(r.status == 2);
      CHECK(count_lines(r.err) == 1);
      CHECK(r.err.rfind("error: --out: ", 0) == 0);
      CHECK(r.err.find(out) != std::string::npos);
      CHECK(s < 5.0);  // each would compute for minutes
    }
    double s = 0;
    const RunResult r = timed(tmp, "reproduce --no-plots --quiet --out " + out, s);
    INFO("reproduce: stderr was: " << r.err);
    CHECK(r.status == 2);
    CHECK(r.err.rfind("error: --out: ", 0) == 0);
    CHECK(s < 5.0);
  }
}

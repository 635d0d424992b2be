// Ctrl-C (issue 10): SIGINT to a running `ddtune tune` stops the search
// cleanly: exit status 130, tuning.json and tuned_config.json hold the best
// point found so far with "interrupted": true, stderr says so; a run that is
// not interrupted says "interrupted": false.
#include <doctest/doctest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>

#include "tests/support/fixtures.h"
#include "tests/support/process.h"

using ddtune::test::count_lines;
using ddtune::test::quoted;
using ddtune::test::run_ddtune;
using ddtune::test::slurp;
using ddtune::test::TempDir;
namespace fs = std::filesystem;

namespace {

/// Starts `ddtune args...` with stderr into `err`, sends SIGINT once its journal
/// holds `records` evaluations, and returns the wait status.
int run_and_interrupt(const std::vector<std::string>& args, const fs::path& journal, const fs::path& err,
                      long records) {
  const pid_t pid = ddtune::test::spawn_ddtune(args, err.string());
  int status = 0;
  bool sent = false;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (!sent && fs::exists(journal) && count_lines(slurp(journal)) >= records + 1) {
      ::kill(pid, SIGINT);
      sent = true;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  CHECK(sent);
  return status;
}

}  // namespace

TEST_CASE("interrupt: SIGINT to tune writes the best point so far, says so and exits with 130") {
  TempDir tmp("interrupt_tune");
  const fs::path cfg = tmp.write("c.json", ddtune::test::kLineTuningConfig);
  const fs::path a = tmp.path / "a", err = tmp.path / "err.txt";
  // A global method and a budget it cannot finish before the signal (ISRES stops
  // only at its budget): interrupted after 20 evaluations.
  const long budget = 100000;
  const int status = run_and_interrupt({"tune", cfg.string(), "--method", "GN_ISRES", "--budget",
                                        std::to_string(budget), "--seed", "3", "--no-plots", "--out", a.string()},
                                       a / ".ddtune-journal", err, 20);
  const std::string text = slurp(err);
  INFO("stderr: " << text);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  CHECK(text.find("tune: interrupted after ") != std::string::npos);
  CHECK(text.find("the outputs hold the best point found so far") != std::string::npos);
  REQUIRE(fs::exists(a / "tuning.json"));
  REQUIRE(fs::exists(a / "tuned_config.json"));
  const auto j = nlohmann::json::parse(slurp(a / "tuning.json"));
  CHECK(j.at("interrupted") == true);
  const long evaluations = j.at("evaluations").get<long>();
  CHECK(evaluations >= 20);
  CHECK(evaluations < budget);
  // The best point is the one written for simulate; its cost is that of its gains.
  const auto tc = nlohmann::json::parse(slurp(a / "tuned_config.json"));
  for (const char* k : {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"}) CHECK(tc.at("controller").at(k) == j.at("gains").at(k));
  CHECK(j.at("history").size() >= 1);
  CHECK(j.at("details").at("nlopt_result") == "interrupted");

  // A run that finishes says "interrupted": false.
  const auto r = run_ddtune(tmp, "tune " + quoted(cfg) + " --method LN_SBPLX --budget 40 --seed 3 --quiet --no-plots "
                                 "--out " + quoted(tmp.path / "b"));
  REQUIRE(r.status == 0);
  CHECK(r.err.find("evaluations, best") == std::string::npos);  // --quiet: no progress lines
  CHECK(nlohmann::json::parse(slurp(tmp.path / "b" / "tuning.json")).at("interrupted") == false);
}

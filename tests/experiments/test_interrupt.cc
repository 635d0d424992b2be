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

namespace {

/// The names in `dir` that a stopped run must not leave: staging and publish
/// folders, temporaries.
std::vector<std::string> sig_leftovers(const fs::path& dir) {
  std::vector<std::string> bad;
  std::error_code ec;
  for (const auto& e : fs::recursive_directory_iterator(dir, ec)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(".ddtune-staging-", 0) == 0 || n == ".ddtune-publish" || n.find(".tmp") != std::string::npos)
      bad.push_back(e.path().string());
  }
  return bad;
}

/// Starts `ddtune args...`, sends `sig` once `ready` holds or after `max_wait_s`,
/// and returns (wait status, seconds from the signal to the exit).
std::pair<int, double> run_and_signal(const std::vector<std::string>& args, int sig, const fs::path& err,
                                      double delay_s) {
  const pid_t pid = ddtune::test::spawn_ddtune(args, err.string());
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  const auto t0 = std::chrono::steady_clock::now();
  ::kill(pid, sig);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
  }
  return {status, std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count()};
}

}  // namespace

TEST_CASE("interrupt: SIGTERM, SIGHUP and a SIGINT to a command that cannot publish a partial result stop at once") {
  TempDir tmp("interrupt_term");
  const fs::path cfg = tmp.write("c.json", ddtune::test::kLineTuningConfig);
  // The default sensitivity study of this problem takes about 1.3 s on 2 cores,
  // close to the signal's delay: a faster host finished it first (exit 0). This
  // one's Morris screening alone takes about a minute on 2 cores (50000
  // trajectories, 350000 runs of 8 s; 170 MB at most), and it comes last.
  nlohmann::json long_study = nlohmann::json::parse(ddtune::test::kLineTuningConfig);
  long_study["sensitivity"] = {{"morris", {{"trajectories", 50000}}}};
  const fs::path long_cfg = tmp.write("long.json", long_study.dump());
  const fs::path err = tmp.path / "err.txt";
  struct Case {
    std::vector<std::string> args;
    int sig, exit;
  };
  const fs::path out = tmp.path / "o";
  // An earlier complete set in the folder: a stopped run must leave it as it was.
  REQUIRE(run_ddtune(tmp, "tune " + quoted(cfg) + " --method LN_SBPLX --budget 20 --quiet --no-plots --out " +
                              quoted(out)).status == 0);
  const std::string before = slurp(out / "tuning.json");
  const std::vector<Case> cases = {
      {{"tune", cfg.string(), "--method", "GN_ISRES", "--budget", "100000", "--quiet", "--out", out.string()}, SIGTERM,
       143},
      {{"tune", cfg.string(), "--method", "GN_ISRES", "--budget", "100000", "--quiet", "--out", out.string()}, SIGHUP,
       129},
      {{"sensitivity", long_cfg.string(), "--quiet", "--out", out.string()}, SIGINT, 130},
      {{"sensitivity", long_cfg.string(), "--quiet", "--out", out.string()}, SIGTERM, 143},
      {{"compare", cfg.string(), "--budget", "100000", "--quiet", "--out", out.string()}, SIGTERM, 143},
  };
  for (const Case& c : cases) {
    CAPTURE(c.args[0]);
    CAPTURE(c.sig);
    const auto result = run_and_signal(c.args, c.sig, err, 1.0);
    const std::string text = slurp(err);
    INFO("stderr: " << text);
    REQUIRE(WIFEXITED(result.first));
    CHECK(WEXITSTATUS(result.first) == c.exit);
    CHECK(result.second < 5.0);  // a hang would be minutes; the measured stop is milliseconds (docs/GUIDE.md, "Ctrl-C and signals")
    CHECK(text.find("nothing new is published") != std::string::npos);
    CHECK(slurp(out / "tuning.json") == before);
    CHECK(sig_leftovers(out).empty());
  }
}

TEST_CASE("interrupt: SIGINT to staircase stops it between steps, marked, exit 130") {
  TempDir tmp("interrupt_staircase");
  const fs::path cfg = tmp.write("c.json", ddtune::test::kLineTuningConfig);
  const fs::path a = tmp.path / "a", err = tmp.path / "err.txt";
  const int status = run_and_interrupt({"staircase", cfg.string(), "--budget-per-step", "400", "--max-sweeps", "5",
                                        "--no-plots", "--out", a.string()},
                                       a / ".ddtune-journal", err, 20);
  const std::string text = slurp(err);
  INFO("stderr: " << text);
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 130);
  REQUIRE(fs::exists(a / "staircase.json"));
  const auto j = nlohmann::json::parse(slurp(a / "staircase.json"));
  CHECK(j.at("interrupted") == true);
  CHECK(text.find("staircase: interrupted after 0 evaluations") == std::string::npos);
}

// --resume (issue 8): a run killed with SIGKILL and resumed from its journal
// publishes the files of an uninterrupted run, bit for bit apart from keys
// naming wall time; a journal of another config is refused with exit 2.
#include <doctest/doctest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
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

std::string stripped(const fs::path& p) {
  return ddtune::test::without_wall_times(nlohmann::json::parse(slurp(p))).dump(1);
}

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

/// Starts `ddtune args...` (stdout and stderr to /dev/null), kills it with
/// SIGKILL once its journal has records and a further random delay has passed
/// (or lets it finish); true if it was killed.
bool run_and_kill(const std::vector<std::string>& args, const fs::path& journal, double max_delay_s) {
  const pid_t pid = ddtune::test::spawn_ddtune(args);
  std::mt19937_64 rng(std::random_device{}());
  const double delay = std::uniform_real_distribution<double>(0.0, max_delay_s)(rng);
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  // Wait for the journal to hold its header and at least one flushed record.
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (fs::exists(journal) && count_lines(slurp(journal)) >= 2) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const auto t1 = std::chrono::steady_clock::now();
  bool killed = false;
  while (true) {
    const pid_t r = ::waitpid(pid, &status, WNOHANG);
    if (r == pid) break;
    if (seconds_since(t1) >= delay) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      killed = WIFSIGNALED(status);
      ddtune::test::wait_until_unlocked(journal.parent_path());
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  MESSAGE("killed " << killed << " after " << seconds_since(t0) << " s (random delay " << delay << " s)");
  return killed;
}

}  // namespace

TEST_CASE("resume: tune killed with SIGKILL and resumed publishes the files of an uninterrupted run") {
  TempDir tmp("resume_tune");
  const fs::path cfg = tmp.write("c.json", ddtune::test::kLineTuningConfig);
  const fs::path a = tmp.path / "a", b = tmp.path / "b";
  for (const std::string method : {"multistart", "LN_BOBYQA"}) {
    CAPTURE(method);
    const std::string opts = " --method " + method + " --budget 240 --seed 3";
    auto t0 = std::chrono::steady_clock::now();
    const auto ra = run_ddtune(tmp, "tune " + quoted(cfg) + opts + " --out " + quoted(a));
    const double full_s = seconds_since(t0);
    REQUIRE(ra.status == 0);
    REQUIRE(fs::exists(a / ".ddtune-journal"));

    fs::remove_all(b);
    const bool killed = run_and_kill({"tune", cfg.string(), "--method", method, "--budget", "240", "--seed", "3",
                                      "--out", b.string()},
                                     b / ".ddtune-journal", 0.5 * full_s);
    (void)killed;
    const auto rb = run_ddtune(tmp, "tune " + quoted(cfg) + opts + " --resume --out " + quoted(b));
    REQUIRE(rb.status == 0);
    CHECK(rb.err.find("resuming from") != std::string::npos);
    for (const char* f : {"tuning.json", "tuned_config.json"}) {
      CAPTURE(f);
      CHECK(stripped(a / f) == stripped(b / f));
    }

    // A finished journal is replayed whole: no search evaluation is simulated again
    // (behaviour, not wall time: timed tests are not kept here).
    const auto rr = run_ddtune(tmp, "tune " + quoted(cfg) + opts + " --resume --out " + quoted(a));
    REQUIRE(rr.status == 0);
    CHECK(rr.err.find(", 0 new") != std::string::npos);
    CHECK(stripped(a / "tuning.json") == stripped(b / "tuning.json"));
  }

  // Another budget, seed or config: refused, one line, exit 2, the journal left alone.
  const std::string before = slurp(a / ".ddtune-journal");
  for (const std::string other : {" --method LN_BOBYQA --budget 100 --seed 3", " --method LN_BOBYQA --budget 240 --seed 4",
                                  " --method LN_SBPLX --budget 240 --seed 3"}) {
    CAPTURE(other);
    const auto r = run_ddtune(tmp, "tune " + quoted(cfg) + other + " --resume --out " + quoted(a));
    CHECK(r.status == 2);
    CHECK(count_lines(r.err) == 1);
    CHECK(r.err.rfind("error: --resume: ", 0) == 0);
  }
  CHECK(slurp(a / ".ddtune-journal") == before);
  const auto none = run_ddtune(tmp, "tune " + quoted(cfg) + " --resume --out " + quoted(tmp.path / "c"));
  CHECK(none.status == 2);
  CHECK(none.err.rfind("error: --resume: ", 0) == 0);
}

TEST_CASE("resume: staircase killed with SIGKILL and resumed publishes the files of an uninterrupted run") {
  TempDir tmp("resume_staircase");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 4, "dt": 0.0025},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}}]}})");
  const fs::path a = tmp.path / "a", b = tmp.path / "b";
  const std::string opts = " --budget-per-step 6 --max-sweeps 1 --no-plots";
  const auto t0 = std::chrono::steady_clock::now();
  const auto ra = run_ddtune(tmp, "staircase " + quoted(cfg) + opts + " --out " + quoted(a));
  const double full_s = seconds_since(t0);
  REQUIRE(ra.status == 0);
  run_and_kill({"staircase", cfg.string(), "--budget-per-step", "6", "--max-sweeps", "1", "--no-plots", "--out",
                b.string()},
               b / ".ddtune-journal", 0.5 * full_s);
  const auto rb = run_ddtune(tmp, "staircase " + quoted(cfg) + opts + " --resume --out " + quoted(b));
  REQUIRE(rb.status == 0);
  CHECK(stripped(a / "staircase.json") == stripped(b / "staircase.json"));
  CHECK(slurp(a / "staircase_steps.dat") == slurp(b / "staircase_steps.dat"));
}

TEST_CASE("resume: sensitivity killed with SIGKILL and resumed publishes the file of an uninterrupted run") {
  TempDir tmp("resume_sensitivity");
  const fs::path cfg = tmp.write("c.json", R"({"base": "paper", "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 3, "dt": 0.0025},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}}]},
    "sensitivity": {"samples": 64, "sweep": {"points": 3}, "sobol": {"base_samples": 64, "bootstrap": 50},
                    "morris": {"trajectories": 8}}})");
  const fs::path a = tmp.path / "a", b = tmp.path / "b";
  const auto t0 = std::chrono::steady_clock::now();
  const auto ra = run_ddtune(tmp, "sensitivity " + quoted(cfg) + " --out " + quoted(a));
  const double full_s = seconds_since(t0);
  REQUIRE(ra.status == 0);
  REQUIRE(fs::exists(a / ".ddtune-journal"));
  run_and_kill({"sensitivity", cfg.string(), "--out", b.string()}, b / ".ddtune-journal", 0.5 * full_s);
  const auto rb = run_ddtune(tmp, "sensitivity " + quoted(cfg) + " --resume --out " + quoted(b));
  REQUIRE(rb.status == 0);
  CHECK(rb.err.find("resuming from") != std::string::npos);
  CHECK(stripped(a / "sensitivity.json") == stripped(b / "sensitivity.json"));

  // A finished journal: every Monte Carlo, Sobol and Morris sample replayed.
  const auto rr = run_ddtune(tmp, "sensitivity " + quoted(cfg) + " --resume --out " + quoted(a));
  REQUIRE(rr.status == 0);
  CHECK(rr.err.find(", 0 new") != std::string::npos);
  CHECK(stripped(a / "sensitivity.json") == stripped(b / "sensitivity.json"));

  // Other gains analysed: another header, refused.
  const fs::path g = tmp.write("g.json", R"({"gains": {"K1": 2, "K2": 1, "K3": 1, "K4": 1, "KP_tau": 1, "KI_tau": 1}})");
  const auto rg = run_ddtune(tmp, "sensitivity " + quoted(cfg) + " --gains " + quoted(g) + " --resume --out " + quoted(a));
  CHECK(rg.status == 2);
  CHECK(rg.err.rfind("error: --resume: ", 0) == 0);
}

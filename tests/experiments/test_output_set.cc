// Output sets (review issue 8, item D): a command's files are published all or
// nothing, concurrent runs into one folder never mix, a killed run leaves a
// complete set, and planted symbolic links are not followed.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "experiments/config/config.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "tests/support/program.h"
#include "tuner/eval/journal.h"

namespace {

using namespace ddtune;
using namespace ddtune::test::program;

json sim_doc(double duration) {
  return {{"base", "paper"},
          {"simulation", {{"dt", 0.001}, {"duration", duration}, {"output_every", 100}}},
          {"target", {{"type", "stationary"}, {"position", {1.0, 1.0}}}}};
}

/// True if `dir` holds a manifest and every file it lists has its size and hash.
bool manifest_matches(const fs::path& dir) {
  if (!fs::exists(dir / OutputSet::kManifest)) return false;
  const json m = json::parse(slurp(dir / OutputSet::kManifest));
  for (const auto& f : m.at("files")) {
    const fs::path p = dir / f.at("path").get<std::string>();
    if (!fs::is_regular_file(fs::symlink_status(p))) return false;
    const std::string text = slurp(p);
    if (text.size() != f.at("size").get<std::size_t>() || fnv1a64_hex(text) != f.at("fnv1a64")) return false;
  }
  return true;
}

/// The last t of a trajectory.csv.
double last_t(const std::string& csv) {
  const std::size_t end = csv.find_last_not_of('\n');
  const std::size_t start = csv.rfind('\n', end) + 1;
  return std::stod(csv.substr(start, csv.find(',', start) - start));
}

bool no_leftovers(const fs::path& dir) {
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string n = e.path().filename().string();
    if (n.rfind(".ddtune-staging-", 0) == 0 || n == OutputSet::kPublish || n.find(".tmp") != std::string::npos)
      return false;
  }
  return true;
}

}  // namespace

TEST_CASE("output set: a temporary a killed run left in the folder is removed by the next set, nothing else") {
  // kill -9 between writing `.NAME.tmp-XXXXXX` and renaming it (the journal or
  // the manifest, written into the folder itself) left one (seen once in CI).
  TempDir tmp("oset_temps");
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  for (const char* n : {".tuning.json.tmp-a1B2c3", ".ddtune-manifest.json.tmp-XyZ789", "notes.tmp", ".tmp-abcdef",
                        "data.tmp-abcdef", ".x.tmp-abc"})
    tmp.write(std::string("out/") + n, "x");
  CHECK(is_stale_temporary(".tuning.json.tmp-a1B2c3"));
  CHECK_FALSE(is_stale_temporary("data.tmp-abcdef"));  // not a hidden name: not ours
  { OutputSet next(out, "--out"); }
  for (const char* n : {"notes.tmp", ".tmp-abcdef", "data.tmp-abcdef", ".x.tmp-abc"}) {
    CAPTURE(n);
    CHECK(fs::exists(out / n));  // a user's files stay
  }
  CHECK_FALSE(fs::exists(out / ".tuning.json.tmp-a1B2c3"));
  CHECK_FALSE(fs::exists(out / ".ddtune-manifest.json.tmp-XyZ789"));
}

TEST_CASE("output set: a second run into a folder that is being written fails at once, naming it") {
  TempDir tmp("oset_lock");
  const fs::path cfg = tmp.write("c.json", sim_doc(1.0).dump());
  const fs::path out = tmp.path / "out";
  {
    OutputSet held(out, "--out");
    const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
    CHECK(r.status == 1);
    CHECK(r.err == "error: --out: another ddtune run is writing into " + out.string() + "\n");
  }
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  CHECK(r.status == 0);
  CHECK(manifest_matches(out));
  CHECK(no_leftovers(out));
}

TEST_CASE("output set: an uncommitted set publishes nothing and leaves no staging folder") {
  TempDir tmp("oset_uncommitted");
  const fs::path out = tmp.path / "out";
  {
    OutputSet s(out, "--out");
    s.write("a.json", "{}\n");
    CHECK_THROWS(write_file_atomic(s.staging() / "sub" / "b.csv", "1\n"));  // its folder was not made
  }
  CHECK(ddtune::test::files_in(out) == 0);
  {
    OutputSet s(out, "--out");
    s.write("a.json", "{}\n");
    s.write("sub/b.csv", "1\n");
    write_file_atomic(s.staging() / "c.txt", "c\n");  // code that writes below staging() joins the set
    CHECK_FALSE(fs::exists(out / "a.json"));
    CHECK_FALSE(fs::exists(out / "c.txt"));
    s.commit();
  }
  CHECK(slurp(out / "a.json") == "{}\n");
  CHECK(slurp(out / "sub" / "b.csv") == "1\n");
  CHECK(slurp(out / "c.txt") == "c\n");
  CHECK(manifest_matches(out));
  CHECK(no_leftovers(out));
}

TEST_CASE("output set: two concurrent simulate runs into one folder never mix (20 rounds)") {
  TempDir tmp("oset_concurrent");
  const fs::path a = tmp.write("a.json", sim_doc(1.0).dump()), b = tmp.write("b.json", sim_doc(1.5).dump());
  // Reference outputs of each run alone.
  REQUIRE(run_ddtune(tmp, "simulate " + quoted(a) + " --out " + quoted(tmp.path / "ra")).status == 0);
  REQUIRE(run_ddtune(tmp, "simulate " + quoted(b) + " --out " + quoted(tmp.path / "rb")).status == 0);
  const std::string ma = slurp(tmp.path / "ra" / "metrics.json"), mb = slurp(tmp.path / "rb" / "metrics.json");
  REQUIRE(ma != mb);
  const fs::path out = tmp.path / "out";
  int both_ok = 0, refused = 0;
  for (int round = 0; round < 20; ++round) {
    const std::string exe = std::string("'") + DDTUNE_EXE + "'";
    const std::string cmd = "cd " + quoted(tmp.path) + " && { (" + exe + " simulate a.json --out out 2>ea; echo $? >sa) & (" +
                            exe + " simulate b.json --out out 2>eb; echo $? >sb) & wait; }";
    REQUIRE(std::system(cmd.c_str()) == 0);
    const std::string sa = slurp(tmp.path / "sa"), sb = slurp(tmp.path / "sb");
    for (const auto& se : {std::pair{sa, std::string("ea")}, std::pair{sb, std::string("eb")}}) {
      const std::string& s = se.first;
      const std::string& e = se.second;
      INFO("round " << round << " stderr: " << slurp(tmp.path / e));
      CAPTURE(s);
      CHECK((s == "0\n" || s == "1\n"));
      if (s == "1\n") {
        ++refused;
        CHECK(slurp(tmp.path / e).find("another ddtune run is writing into out") != std::string::npos);
      }
    }
    both_ok += sa == "0\n" && sb == "0\n";
    const std::string csv = slurp(out / "trajectory.csv"), metrics = slurp(out / "metrics.json");
    const double t = last_t(csv);
    CAPTURE(round);
    CHECK((t == 1.0 || t == 1.5));
    CHECK(metrics == (t == 1.0 ? ma : mb));  // the pair comes from one run
    CHECK(manifest_matches(out));
    CHECK(no_leftovers(out));
  }
  MESSAGE("rounds where both ran: " << both_ok << ", runs refused as busy: " << refused);
}

namespace {

/// Runs `ddtune <command> <cfg> --out <out> --seed <seed>` (stderr to
/// /dev/null) and sends it SIGKILL after `delay_s`; true if the kill landed
/// before it finished.
bool start_and_kill(const char* command, const fs::path& cfg, const fs::path& out, long seed, double delay_s) {
  const pid_t pid = ::fork();
  REQUIRE(pid >= 0);
  if (pid == 0) {
    const std::string s = std::to_string(seed);
    if (!::freopen("/dev/null", "w", stderr)) ::_exit(127);
    ::execl(DDTUNE_EXE, "ddtune", command, cfg.c_str(), "--out", out.c_str(), "--seed", s.c_str(), nullptr);
    ::_exit(127);
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(delay_s));
  ::kill(pid, SIGKILL);
  int st = 0;
  ::waitpid(pid, &st, 0);
  ddtune::test::wait_until_unlocked(out);
  return WIFSIGNALED(st);
}

}  // namespace

TEST_CASE("output set: kill -9 at random points of tune leaves the old or the new complete set") {
  TempDir tmp("oset_kill");
  json doc = sim_doc(1.0);
  doc["tuning"] = {{"scenarios",
                    {{{"name", "short"},
                      {"simulation", {{"dt", 0.0025}, {"duration", 1.0}}},
                      {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                      {"terms", {{"rms_error", 1}}}}}},
                   {"free", {"K3", "KP_tau", "KI_tau"}},
                   {"budget", 60},
                   {"method", "GN_CRS2_LM"}};
  const fs::path cfg = tmp.write("c.json", doc.dump());
  const fs::path out = tmp.path / "out";
  const auto t0 = std::chrono::steady_clock::now();
  REQUIRE(run_ddtune(tmp, "tune " + quoted(cfg) + " --out " + quoted(out) + " --seed 1").status == 0);
  const double full = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  auto consistent = [&] {
    if (!manifest_matches(out)) return false;
    const json t = json::parse(slurp(out / "tuning.json")), c = json::parse(slurp(out / "tuned_config.json"));
    for (const char* k : {"K1", "K2", "K3", "K4", "KP_tau", "KI_tau"})
      if (t.at("gains").at(k) != c.at("controller").at(k)) return false;
    return true;
  };
  REQUIRE(consistent());
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> when(0.0, 1.2 * full);
  int killed = 0, finished = 0, rolled_forward = 0;
  for (int round = 0; round < 20; ++round) {
    (start_and_kill("tune", cfg, out, round + 2, when(rng)) ? killed : finished) += 1;
    CAPTURE(round);
    if (fs::exists(out / OutputSet::kPublish)) {  // killed after the commit point: the next set rolls it forward
      ++rolled_forward;
      OutputSet next(out, "--out");
    }
    CHECK(consistent());
    { OutputSet next(out, "--out"); }  // removes a killed run's staging folder
    CHECK(no_leftovers(out));
  }
  MESSAGE("tune alone: " << full << " s; killed " << killed << ", finished " << finished << ", rolled forward "
                         << rolled_forward);
}

TEST_CASE("output set: kill -9 at random points of compare leaves the old or the new complete set") {
  // compare writes many files (comparison.json, responses/, figures): every
  // one listed in the manifest must be of one run, and comparison.json's seed
  // must be the one that run was given.
  TempDir tmp("oset_kill_compare");
  json doc = sim_doc(1.0);
  doc["simulation"]["dt"] = 0.01;  // compare's staircase runs its own 10-20 s steps at this dt
  doc["deployment"] = "ideal";      // (a 200 Hz controller needs a dt that divides 5 ms)
  doc["simulation"]["output_every"] = 1;
  doc["tuning"] = {{"scenarios",
                    {{{"name", "short"},
                      {"simulation", {{"dt", 0.01}, {"duration", 1.0}}},
                      {"target", {{"type", "stationary"}, {"position", {1.0, 0.5}}}},
                      {"terms", {{"rms_error", 1}}}}}},
                   {"free", {"K3", "KP_tau", "KI_tau"}},
                   {"budget", 30},
                   {"methods", {"GN_CRS2_LM", "LN_BOBYQA"}}};
  const fs::path cfg = tmp.write("c.json", doc.dump());
  const fs::path out = tmp.path / "out";
  const auto t0 = std::chrono::steady_clock::now();
  REQUIRE(run_ddtune(tmp, "compare " + quoted(cfg) + " --out " + quoted(out) + " --seed 1").status == 0);
  const double full = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  long last_seed = 1;
  auto consistent = [&] { return manifest_matches(out) && fs::exists(out / "comparison.json"); };
  REQUIRE(consistent());
  std::mt19937 rng(9);
  std::uniform_real_distribution<double> when(0.0, 1.2 * full);
  int killed = 0, finished = 0;
  for (int round = 0; round < 10; ++round) {
    const long seed = round + 2;
    (start_and_kill("compare", cfg, out, seed, when(rng)) ? killed : finished) += 1;
    CAPTURE(round);
    if (fs::exists(out / OutputSet::kPublish)) OutputSet next(out, "--out");  // roll forward
    REQUIRE(consistent());
    // The published set is the previous one or this round's, never another.
    const json c = json::parse(slurp(out / "comparison.json"));
    REQUIRE(c.contains("seed"));
    const long s = c.at("seed").get<long>();
    CHECK((s == last_seed || s == seed));
    last_seed = s;
    { OutputSet next(out, "--out"); }
    CHECK(no_leftovers(out));
  }
  MESSAGE("compare alone: " << full << " s; killed " << killed << ", finished " << finished);
}

TEST_CASE("output set: a publish interrupted after its commit point is rolled forward") {
  TempDir tmp("oset_rollforward");
  const fs::path out = tmp.path / "out";
  {
    OutputSet s(out, "--out");
    s.write("x.json", "old x\n");
    s.write("y.json", "old y\n");
    s.commit();
  }
  // What a kill between the renames leaves: x already moved, y and the manifest not.
  const fs::path pub = out / OutputSet::kPublish;
  fs::create_directories(pub);
  std::ofstream(pub / "y.json") << "new y\n";
  std::ofstream(out / "x.json") << "new x\n";
  const json manifest = {{"files",
                          {{{"path", "x.json"}, {"size", 6}, {"fnv1a64", fnv1a64_hex("new x\n")}},
                           {{"path", "y.json"}, {"size", 6}, {"fnv1a64", fnv1a64_hex("new y\n")}}}}};
  std::ofstream(pub / OutputSet::kManifest) << manifest.dump();
  fs::remove(out / OutputSet::kManifest);
  CHECK_FALSE(manifest_matches(out));  // a reader sees the set is incomplete
  { OutputSet next(out, "--out"); }
  CHECK(slurp(out / "y.json") == "new y\n");
  CHECK(manifest_matches(out));
  CHECK(no_leftovers(out));

  // A kill after the manifest was moved in, before the publish folder was
  // removed (found by the kill test under load): the set in the folder is
  // complete, and rolling forward must keep its manifest.
  fs::create_directories(pub / "responses");
  { OutputSet next(out, "--out"); }
  CHECK(manifest_matches(out));
  CHECK(no_leftovers(out));
}

TEST_CASE("output set: planted symbolic links are not followed") {
  TempDir tmp("oset_symlinks");
  const fs::path cfg = tmp.write("c.json", sim_doc(1.0).dump());
  const fs::path victim = tmp.write("victim.txt", "precious\n");
  const fs::path victim_dir = tmp.path / "victim_dir";
  fs::create_directories(victim_dir);
  const fs::path out = tmp.path / "out";
  fs::create_directories(out);
  // The old predictable temporary names, a would-be publish folder, a stale
  // staging folder and the outputs themselves, each a link to the victim.
  const std::vector<std::string> planted = {".metrics.json.tmp" + std::to_string(::getpid() + 1),
                                           ".trajectory.csv.tmp-AAAAAA", "metrics.json", ".ddtune-staging-AAAAAA"};
  for (const std::string& name : planted)
    fs::create_symlink(victim, out / name);
  fs::create_symlink(victim_dir, out / OutputSet::kPublish);
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  CHECK(slurp(victim) == "precious\n");
  CHECK(fs::is_empty(victim_dir));
  CHECK(fs::is_regular_file(fs::symlink_status(out / "metrics.json")));
  CHECK(manifest_matches(out));

  // A temporary is created with O_EXCL beside its file: a link there is never opened.
  fs::create_symlink(victim, tmp.path / "plain.tmp-link");
  write_file_atomic(tmp.path / "plain", "new\n");
  CHECK(slurp(victim) == "precious\n");
  CHECK(slurp(tmp.path / "plain") == "new\n");
}

TEST_CASE("output set: a planted manifest naming a path that leaves the folder writes nothing outside it") {
  TempDir tmp("oset_escape");
  const fs::path out = tmp.path / "a" / "out";
  const fs::path victim = tmp.write("VICTIM", "precious\n");
  fs::create_directories(out);
  const fs::path pub = out / OutputSet::kPublish;
  fs::create_directories(pub / "a");
  std::ofstream(pub / "a" / "x") << "evil\n";
  // Every spelling of a path that leaves --out, or names the set's own files.
  const std::vector<std::string> bad = {"a/../../VICTIM", "../VICTIM", "a/./../../../VICTIM", "/tmp/VICTIM", "",
                                        ".", "a/..", ".ddtune-manifest.json", "a/.ddtune-publish/x"};
  json files = json::array();
  for (const std::string& b : bad) files.push_back({{"path", b}, {"size", 5}, {"fnv1a64", fnv1a64_hex("evil\n")}});
  files.push_back({{"path", 7}});  // not even a string
  std::ofstream(pub / OutputSet::kManifest) << json{{"files", files}}.dump();
  { OutputSet next(out, "--out"); }
  CHECK(slurp(victim) == "precious\n");
  CHECK_FALSE(fs::exists(pub));  // never stuck: the publish folder is gone
  CHECK_FALSE(fs::exists(out / OutputSet::kManifest));  // the refused set is not published as complete
  for (const std::string& b : bad) {
    CAPTURE(b);
    CHECK_FALSE(safe_set_path(b));
  }
  CHECK(safe_set_path("responses/line.csv"));
  CHECK(safe_set_path("tuning.json"));
}

TEST_CASE("output set: a name taken by a folder is found before the computing, and the folder still works") {
  TempDir tmp("oset_taken");
  const fs::path cfg = tmp.write("c.json", sim_doc(1.0).dump());
  const fs::path out = tmp.path / "out";
  fs::create_directories(out / "metrics.json" / "inner");  // say, from an earlier --out out/metrics.json
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  CHECK(r.status == 2);
  CHECK(r.err.find("metrics.json is a folder") != std::string::npos);
  CHECK(r.err.find("--out") != std::string::npos);
  CHECK(no_leftovers(out));

  // A name only found at commit (no declared names): the old set stays, the
  // folder is not stuck, and the next set once the name is free publishes.
  {
    OutputSet s(out, "--out");
    s.write("x.json", "old\n");
    s.commit();
  }
  fs::create_directories(out / "y.json");
  {
    OutputSet s(out, "--out");
    s.write("x.json", "new\n");
    s.write("y.json", "new\n");
    CHECK_THROWS_WITH_AS(s.commit(), doctest::Contains("y.json is a folder"), ConfigError);
  }
  CHECK(slurp(out / "x.json") == "old\n");
  CHECK(manifest_matches(out));
  CHECK(no_leftovers(out));
  fs::remove_all(out / "y.json");
  {
    OutputSet s(out, "--out");
    s.write("y.json", "new\n");
    s.commit();
  }
  CHECK(manifest_matches(out));

  // A file where the set needs a folder.
  std::ofstream(out / "responses") << "a file\n";
  CHECK(!publish_collision(out, "responses/line.csv", false).empty());
  CHECK_THROWS_AS(OutputSet(out, "--out", {"responses/"}), ConfigError);
}

TEST_CASE("output set: a planted link where the set needs a folder is replaced, never followed") {
  TempDir tmp("oset_linkdir");
  const fs::path out = tmp.path / "out";
  const fs::path elsewhere = tmp.path / "elsewhere";
  fs::create_directories(elsewhere);
  fs::create_directories(out);
  fs::create_symlink(elsewhere, out / "responses");
  CHECK(publish_collision(out, "responses/line.csv", false).empty());
  for (int round = 0; round < 2; ++round) {  // and the folder keeps working
    OutputSet s(out, "--out");
    s.write("responses/line.csv", "t,x\n");
    s.commit();
  }
  CHECK(fs::is_empty(elsewhere));
  CHECK(fs::is_directory(fs::symlink_status(out / "responses")));
  CHECK(slurp(out / "responses" / "line.csv") == "t,x\n");
  CHECK(manifest_matches(out));
}

TEST_CASE("output set: a link inside a planted publish folder never takes a file from outside --out") {
  TempDir tmp("oset_publish_link");
  const fs::path out = tmp.path / "out";
  const fs::path victim = tmp.path / "victim";
  fs::create_directories(victim / "deeper");
  std::ofstream(victim / "secret") << "SECRET\n";
  std::ofstream(victim / "deeper" / "secret") << "SECRET\n";
  const fs::path pub = out / OutputSet::kPublish;
  fs::create_directories(pub / "a");
  fs::create_symlink(victim, pub / "sub");           // a link at the first component
  fs::create_symlink(victim / "deeper", pub / "a" / "b");  // and at a deeper one
  const json manifest = {{"files",
                          {{{"path", "sub/secret"}, {"size", 7}, {"fnv1a64", fnv1a64_hex("SECRET\n")}},
                           {{"path", "a/b/secret"}, {"size", 7}, {"fnv1a64", fnv1a64_hex("SECRET\n")}}}}};
  std::ofstream(pub / OutputSet::kManifest) << manifest.dump();
  { OutputSet next(out, "--out"); }
  CHECK(slurp(victim / "secret") == "SECRET\n");
  CHECK(slurp(victim / "deeper" / "secret") == "SECRET\n");
  CHECK_FALSE(fs::exists(out / "sub" / "secret"));
  CHECK_FALSE(fs::exists(out / "a" / "b" / "secret"));
  CHECK_FALSE(fs::exists(pub));
}

TEST_CASE("output set: the manifest's own name taken by a folder is found before the computing") {
  TempDir tmp("oset_manifest_taken");
  const fs::path cfg = tmp.write("c.json", sim_doc(1.0).dump());
  const fs::path out = tmp.path / "out";
  fs::create_directories(out / OutputSet::kManifest / "inner");
  const RunResult r = run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out));
  CHECK(r.status == 2);
  CHECK(r.err.find(".ddtune-manifest.json is a folder") != std::string::npos);
  fs::remove_all(out / OutputSet::kManifest);
  CHECK(run_ddtune(tmp, "simulate " + quoted(cfg) + " --out " + quoted(out)).status == 0);
  CHECK(manifest_matches(out));
}

TEST_CASE("output set: a run whose journal was found tampered publishes nothing (exit 2 at --resume)") {
  TempDir tmp("oset_tampered");
  const fs::path out = tmp.path / "out";
  {
    OutputSet s(out, "--out");
    s.write("x.json", "old\n");
    s.commit();
  }
  ddtune::Journal j(out / ddtune::Journal::kFileName, "h", false);
  j.mark_tampered();
  OutputSet s(out, "--out");
  s.watch(&j);
  s.write("x.json", "new\n");
  CHECK_THROWS_WITH_AS(s.commit(), doctest::Contains("disagrees with its re-evaluation"), ConfigError);
  CHECK(slurp(out / "x.json") == "old\n");
}

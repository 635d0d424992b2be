// The same bytes on every x86-64 host (issue 25, item 3): tune, compare and
// sensitivity run twice, once as this machine runs them and once as the
// plainest x86-64 host would: the generic lane code (DDTUNE_BATCH_ISA=x86-64)
// and glibc's libm without its FMA variants (GLIBC_TUNABLES hides AVX2 and FMA
// from glibc's ifunc resolver; those variants differ from the plain ones in the
// last bit for about 1 in 1400 arguments of exp, log, pow, sin and cos). Every
// output file must be the same, measured wall times aside. Before ddtune had its
// own exp, log, log10 and 10^x (core/base/detmath.h), the search coordinates, the
// staircase's grid and the odometry noise went through libm and this failed.
#include <doctest/doctest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "tests/support/fixtures.h"
#include "tests/support/process.h"

using nlohmann::json;
namespace fs = std::filesystem;

namespace {

std::set<std::string> relative_files(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(dir))
    if (e.is_regular_file() && e.path().filename().string()[0] != '.')  // not the journal, manifest or lock
      names.insert(e.path().lexically_relative(dir).string());
  return names;
}

/// Files of `a` and `b` that differ (JSON compared without its "wall" keys);
/// a file in only one of them counts too.
std::vector<std::string> differing_files(const fs::path& a, const fs::path& b) {
  const std::set<std::string> na = relative_files(a), nb = relative_files(b);
  std::vector<std::string> bad;
  for (const std::string& n : na) {
    if (!nb.count(n)) {
      bad.push_back(n + " (only in one)");
      continue;
    }
    const std::string ta = ddtune::test::slurp(a / n), tb = ddtune::test::slurp(b / n);
    if (fs::path(n).extension() == ".json") {
      if (ddtune::test::without_wall_times(json::parse(ta)) != ddtune::test::without_wall_times(json::parse(tb)))
        bad.push_back(n);
    } else if (ta != tb) {
      bad.push_back(n);
    }
  }
  for (const std::string& n : nb)
    if (!na.count(n)) bad.push_back(n + " (only in one)");
  return bad;
}

}  // namespace

TEST_CASE("host bits: tune, compare and sensitivity write the same files on the plainest x86-64 ISA and libm") {
  ddtune::test::TempDir tmp("host_bits");
  json doc = json::parse(ddtune::test::kLineTuningConfig);  // the default deployment: sampled, late, noisy
  doc["tuning"]["scenarios"][0]["simulation"]["duration"] = 4;
  doc["tuning"]["methods"] = {"auto", "LN_BOBYQA", "GN_ISRES", "ceres"};
  doc["sensitivity"] = {{"samples", 24},
                        {"sweep", {{"points", 7}}},
                        {"sobol", {{"base_samples", 16}, {"bootstrap", 10}}},
                        {"morris", {{"trajectories", 4}}}};
  const fs::path cfg = tmp.write("c.json", doc.dump());
  const std::string plain = "DDTUNE_BATCH_ISA=x86-64 GLIBC_TUNABLES=glibc.cpu.hwcaps=-AVX2,-FMA,-AVX512F";
  MESSAGE("this host: FMA " << (__builtin_cpu_supports("fma") ? "yes" : "no (both runs use the plain libm)")
                            << ", AVX-512F " << (__builtin_cpu_supports("avx512f") ? "yes" : "no"));
  for (const std::string cmd : {"tune --budget 150 --seed 4", "compare --budget 120 --seed 2", "sensitivity"}) {
    CAPTURE(cmd);
    const fs::path a = tmp.path / "own", b = tmp.path / "plain";
    fs::remove_all(a);
    fs::remove_all(b);
    const std::string args = cmd + " " + ddtune::test::quoted(cfg) + " --no-plots --quiet --out ";
    const ddtune::test::RunResult ra = ddtune::test::run_ddtune(tmp, args + ddtune::test::quoted(a));
    REQUIRE_MESSAGE(ra.status == 0, ra.err);
    const ddtune::test::RunResult rb = ddtune::test::run_ddtune(tmp, plain, args + ddtune::test::quoted(b));
    REQUIRE_MESSAGE(rb.status == 0, rb.err);
    CHECK(ddtune::test::files_in(a) >= 2);
    const std::vector<std::string> bad = differing_files(a, b);
    CHECK_MESSAGE(bad.empty(), bad.size() << " files differ, the first " << (bad.empty() ? "" : bad.front()));
  }
}

TEST_CASE("host bits: ddtune's own libraries call no libm function whose last bit depends on the host") {
  // The deterministic guard behind the test above (whose libm half is a sample:
  // a differing last bit shows in a run only if one of its arguments hits one).
  // glibc dispatches these at run time (FMA variants) or does not specify their
  // last bit; ddtune uses det::'s (core/base/detmath.h). Correctly rounded or
  // exact ones (sqrt, fmod, floor, ldexp, ...) are fine, and so is hypot, whose
  // x86-64 glibc has no FMA variant (identical under both in 2e6 arguments).
  // NLopt's and Ceres' own calls (ISRES's Gaussian mutations, Ceres' trust
  // region update) are outside ddtune's libraries and not covered.
  const fs::path dir = fs::path(DDTUNE_EXE).parent_path();
  const std::set<std::string> banned = {"exp", "exp2", "exp10", "expm1", "log", "log2", "log10", "log1p",
                                        "pow", "sin", "cos", "tan", "sincos", "asin", "acos", "atan",
                                        "atan2", "sinh", "cosh", "tanh", "cbrt", "erf", "erfc", "lgamma",
                                        "tgamma", "expf", "logf", "powf", "sinf", "cosf", "sincosf"};
  if (std::system("nm --version >/dev/null 2>&1") != 0) {
    MESSAGE("nm (binutils) not found: the import check is skipped");
    return;
  }
  std::vector<std::string> found;
  // nm's lines "file:object: U symbol" for the banned symbols `file` imports.
  auto scan = [&](const fs::path& file) {
    FILE* pipe = ::popen(("nm --undefined-only -A " + ddtune::test::quoted(file) + " 2>/dev/null").c_str(), "r");
    REQUIRE(pipe != nullptr);
    char line[4096];
    while (std::fgets(line, sizeof line, pipe)) {
      std::string l(line);
      while (!l.empty() && (l.back() == '\n' || l.back() == ' ')) l.pop_back();
      if (banned.count(l.substr(l.find_last_of(' ') + 1))) found.push_back(l);
    }
    CHECK(::pclose(pipe) == 0);
  };
  int archives = 0;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.rfind("libddtune_", 0) != 0 || e.path().extension() != ".a") continue;
    ++archives;
    scan(e.path());
  }
  // The program's own sources (experiments/cli, main) are compiled into the
  // executable, which also holds Ceres (linked statically): their objects.
  int objects = 0;
  const fs::path exe_objects = dir / "CMakeFiles" / "ddtune.dir";
  if (fs::exists(exe_objects))
    for (const auto& e : fs::recursive_directory_iterator(exe_objects))
      if (e.path().extension() == ".o") {
        ++objects;
        scan(e.path());
      }
  MESSAGE(archives << " libraries and " << objects << " objects of the program checked");
  CHECK(archives >= 5);  // core, cost, tuner, config, studies, ...
  CHECK_MESSAGE(found.empty(), found.size() << " imports, the first " << (found.empty() ? "" : found.front()));
}

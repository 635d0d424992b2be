// The standing hostile suite's property test (issue 23): random configurations
// near the validity boundaries, built from the field tables (every numeric
// field of robot, motor, controller, simulation and deployment can be hit),
// given to `simulate` and, less often, to `tune`. For every one:
//   - the exit status is 0 or 2, never a crash, a signal or a hang;
//   - exit 2 is one line on stderr, "error: <where>: ...", and nothing below --out;
//   - exit 0 leaves no NaN or infinity in any output file;
//   - nothing is written outside --out (the working folder holds the config
//     and the output folder only).
// The generator is seeded: a failure names its case, and the same seed
// reproduces it.
#include <doctest/doctest.h>

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <random>
#include <regex>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "core/params.h"
#include "tests/support/process.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct NumericField {
  std::vector<std::string> path;  ///< JSON keys down to the field
  ddtune::FieldKind kind;
};

template <typename S>
void collect_fields(std::vector<NumericField>& out, const std::vector<std::string>& prefix = {}) {
  for (const ddtune::FieldGroup<S>& g : ddtune::field_table<S>())
    for (const ddtune::Field<S>& f : g.fields) {
      if (f.kind != ddtune::FieldKind::kNumber && f.kind != ddtune::FieldKind::kInteger &&
          f.kind != ddtune::FieldKind::kPoint && f.kind != ddtune::FieldKind::kInterval)
        continue;
      NumericField n{prefix, f.kind};
      for (const std::string& p : g.path) n.path.push_back(p);
      n.path.push_back(f.name);
      out.push_back(n);
    }
}

std::vector<NumericField> all_numeric_fields() {
  std::vector<NumericField> v;
  collect_fields<ddtune::RobotParams>(v);
  collect_fields<ddtune::MotorParams>(v);
  collect_fields<ddtune::ControllerOptions>(v);
  collect_fields<ddtune::Gains>(v);
  collect_fields<ddtune::InitialState>(v);
  collect_fields<ddtune::SimOptions>(v);
  collect_fields<ddtune::Deployment>(v);
  return v;
}

/// A value at or beyond the edge of what a field accepts, or of another type.
json boundary_value(std::mt19937_64& rng, ddtune::FieldKind kind) {
  static const std::vector<double> numbers = {0.0,   -0.0,  5e-324, 2.2e-308, 1e-300, 1e-12, -1e-12, -1.0,
                                              1e-3,  0.5,   1.0,    2.0,      63.0,   1e6,   1e9,    1e300,
                                              -1e300, 1.7976931348623157e308, 0.0025, 12.0};
  std::uniform_int_distribution<int> pick(0, 99);
  const int p = pick(rng);
  auto number = [&] { return numbers[std::uniform_int_distribution<std::size_t>(0, numbers.size() - 1)(rng)]; };
  if (p < 6) return "12";
  if (p < 9) return nullptr;
  if (p < 11) return true;
  if (p < 13) return json::object();
  if (p < 16) return json::array();
  if (kind == ddtune::FieldKind::kPoint || kind == ddtune::FieldKind::kInterval || p < 20)
    return json::array({number(), number()});
  return number();
}

void set_at(json& doc, const std::vector<std::string>& path, const json& value) {
  json* at = &doc;
  for (std::size_t i = 0; i + 1 < path.size(); ++i) {
    if (!at->is_object()) return;
    at = &(*at)[path[i]];
    if (at->is_null()) *at = json::object();
  }
  if (at->is_object()) (*at)[path.back()] = value;
}

/// Runs ddtune with a watchdog: -1 if it had to be killed after `limit_s`.
int run_bounded(const std::vector<std::string>& args, const fs::path& err, double limit_s) {
  const pid_t pid = ddtune::test::spawn_ddtune(args, err.string());
  const auto t0 = std::chrono::steady_clock::now();
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() > limit_s) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return status;
}

std::set<std::string> names_in(const fs::path& dir) {
  std::set<std::string> s;
  for (const auto& e : fs::recursive_directory_iterator(dir)) s.insert(e.path().lexically_relative(dir).string());
  return s;
}

/// Files below `dir` that hold a NaN or an infinity, written any way a
/// program writes one.
std::vector<std::string> nonfinite_files(const fs::path& dir) {
  static const std::regex bad(R"((^|[^A-Za-z_])(-?nan|-?inf|infinity)([^A-Za-z_]|$))", std::regex::icase);
  std::vector<std::string> v;
  for (const auto& e : fs::recursive_directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().extension() == ".png") continue;
    if (std::regex_search(ddtune::test::slurp(e.path()), bad)) v.push_back(e.path().filename().string());
  }
  return v;
}

}  // namespace

TEST_CASE("hostile property: random configs near the boundaries exit 0 or 2, with finite outputs, inside --out") {
  ddtune::test::TempDir tmp("hostile_property");
  const std::vector<NumericField> fields = all_numeric_fields();
  REQUIRE(fields.size() > 40);
  std::mt19937_64 rng(20261221);
  const json base = {{"base", "paper"},
                     {"simulation", {{"dt", 0.0025}, {"duration", 0.5}, {"output_every", 10}}},
                     {"target", {{"type", "stationary"}, {"position", {0.5, 0.5}}}}};
  const fs::path err = tmp.path / "err.txt";
  int ok = 0, refused = 0;
  const int cases = 140;
  for (int k = 0; k < cases; ++k) {
    json doc = base;
    const int hits = 1 + static_cast<int>(rng() % 3);
    std::string what;
    for (int h = 0; h < hits; ++h) {
      const NumericField& f = fields[rng() % fields.size()];
      const json v = boundary_value(rng, f.kind);
      set_at(doc, f.path, v);
      for (const std::string& p : f.path) what += "/" + p;
      what += "=" + v.dump() + " ";
    }
    const bool tune = k % 10 == 9;  // every tenth case tunes (a small budget, the default problem)
    const fs::path work = tmp.path / ("case" + std::to_string(k));
    fs::create_directories(work);
    const fs::path cfg = work / "c.json";
    std::ofstream(cfg) << doc.dump();
    const fs::path out = work / "out";
    std::vector<std::string> args = {tune ? "tune" : "simulate", cfg.string(), "--out", out.string(), "--no-plots"};
    if (tune) args.insert(args.end(), {"--budget", "4", "--quiet"});
    CAPTURE(k);
    CAPTURE(what);
    const int status = run_bounded(args, err, tune ? 240.0 : 60.0);
    const std::string text = ddtune::test::slurp(err);
    INFO("stderr: " << text);
    REQUIRE_MESSAGE(status != -1, "a hang");
    REQUIRE_MESSAGE(WIFEXITED(status), "ended by a signal");
    const int code = WEXITSTATUS(status);
    CHECK((code == 0 || code == 2));
    // Nothing outside --out: the case folder holds the config and the output folder only.
    for (const std::string& n : names_in(work)) {
      const bool inside = n == "c.json" || n == "out" || n.rfind("out/", 0) == 0;
      CHECK_MESSAGE(inside, "written outside --out: " << n);
    }
    if (code == 2) {
      ++refused;
      CHECK(ddtune::test::count_lines(text) == 1);
      CHECK(text.rfind("error: ", 0) == 0);
      CHECK(ddtune::test::files_in(out) == 0);
    } else if (code == 0) {
      ++ok;
      const std::vector<std::string> bad = nonfinite_files(out);
      CHECK_MESSAGE(bad.empty(), "NaN or inf in " << (bad.empty() ? "" : bad.front()));
    }
    fs::remove_all(work);
  }
  MESSAGE("hostile property: " << cases << " configs, " << ok << " ran, " << refused << " refused with exit 2");
  CHECK(ok > 5);  // the generator reaches both sides of the boundary
  CHECK(refused > 5);
}

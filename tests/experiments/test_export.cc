// The generated C controller is the controller (issue 11, item 3; docs/DEPLOY.md):
// the C code of generate_c_controller() for several gain sets, rates and every
// anti-windup mode and integrator initialisation is compiled with the system C
// compiler (cc -std=c99 -pedantic -Wall -Wextra -Werror -ffp-contract=off),
// loaded with dlopen and run in closed loop against ddtune's plant in sampled
// mode (rollout_sampled_observed): its voltages at every sample and the whole
// trajectory must equal ddtune's own sampled-mode run bit for bit. The same
// code compiled with -fsanitize=undefined runs the recorded inputs in a small
// C harness and must give the same voltages, without a UBSan report.
// Skipped (a doctest message) when no C compiler can be run.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Warray-bounds"
#endif
#include <dlfcn.h>
#include <doctest/doctest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "core/rollout.h"
#include "experiments/deploy/c_export.h"
#include "tests/support/fixtures.h"
#include "tests/support/process.h"

namespace {

using namespace ddtune;
using nlohmann::json;
using ddtune::test::TempDir;
using ddtune::test::slurp;

// The generated structs (all doubles, so the layouts are these).
struct CTarget { double x, y, vx, vy; };
struct CMeas { double x, y, phi, v, omega; };
struct CState { double z_r, z_l; };
struct COut { double V_r, V_l; };
using InitFn = void (*)(CState*, const CTarget*, const CMeas*);
using StepFn = COut (*)(CState*, const CTarget*, const CMeas*, double);

constexpr const char* kCFlags = "-std=c99 -pedantic -Wall -Wextra -Werror -ffp-contract=off";

std::string quoted(const std::string& p) { return ddtune::test::quoted(std::filesystem::path(p)); }

bool have_cc() { return std::system("cc --version >/dev/null 2>&1") == 0; }

bool bits_equal(double a, double b) { return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b); }

struct ExportCase {
  std::string name;
  json controller;  // gains and options
  json target;
  double period;
  bool inductance = false;
  double phi0 = 0;
  json deployment = nullptr;  // a deployment (then period is 1 / its rate), or none: plain sampled mode
};

// One observed sample: the plant state and the applied voltages.
struct ExportRow {
  State<double> X;
  double V_r, V_l;
};

Scenario scenario_of(const ExportCase& c) {
  json ctl = c.controller;
  json patch = {{"motor", {{"inductance", c.inductance}}},
                {"simulation", {{"dt", 0.001}, {"duration", 4.0}, {"initial_state", {{"phi", c.phi0}}}}},
                {"target", c.target}};
  if (c.deployment.is_null()) {
    ctl["mode"] = "sampled";
    ctl["period"] = c.period;
  } else {
    patch["deployment"] = c.deployment;
  }
  patch["controller"] = ctl;
  return ddtune::test::paper_config(patch).scenario;
}

Gains export_gains_of(const json& ctl) {
  Gains g;
  for (int i = 0; i < Gains::kSize; ++i) g[i] = ctl.at(Gains::kNames[static_cast<std::size_t>(i)]).get<double>();
  return g;
}

ControllerExport export_of(const Scenario& sc, const Gains& g, const std::string& prefix) {
  ControllerExport e;
  e.prefix = prefix;
  e.gains = g;
  e.options = sc.controller;
  e.V_max = sc.motor.V_max;
  e.rate_hz = 1.0 / sc.controller.period;
  e.z_steps = std::lround(sc.controller.period / sc.sim.dt);
  e.substeps = substeps_per_step(sc);
  e.version = "test";
  e.date = "2000-01-01";
  e.robot = "the paper's robot */ with a comment terminator";
  e.cost = "none";
  return e;
}

// Writes PREFIX.h / PREFIX.c into `dir`; returns the .c path.
std::string write_code(const TempDir& tmp, const ControllerExport& e) {
  const GeneratedCode code = generate_c_controller(e);
  tmp.write(e.prefix + ".h", code.header);
  return tmp.write(e.prefix + ".c", code.source).string();
}

// Compiles; returns "" on success, else the compiler's messages.
std::string compile(const TempDir& tmp, const std::string& args) {
  const std::string log = (tmp.path / "cc.log").string();
  const int rc = std::system(("cc " + args + " >" + quoted(log) + " 2>&1").c_str());
  return rc == 0 ? std::string() : "cc " + args + ":\n" + slurp(log) + "(exit " + std::to_string(rc) + ")";
}

struct Loaded {
  void* handle = nullptr;
  InitFn init = nullptr;
  StepFn step = nullptr;
  ~Loaded() {
    if (handle) dlclose(handle);
  }
};

void run_case(const TempDir& tmp, const ExportCase& c, int index, std::vector<std::vector<ExportRow>>& runs) {
  CAPTURE(c.name);
  const Scenario sc = scenario_of(c);
  REQUIRE(!validate(sc));
  const Gains g = export_gains_of(c.controller);
  const std::string prefix = "ctl" + std::to_string(index);
  const std::string src = write_code(tmp, export_of(sc, g, prefix));
  const std::string so = (tmp.path / ("lib" + prefix + ".so")).string();
  const std::string err = compile(tmp, std::string(kCFlags) + " -O2 -fPIC -shared -o " + quoted(so) + " " + quoted(src) + " -lm");
  REQUIRE_MESSAGE(err.empty(), err);
  Loaded lib;
  lib.handle = dlopen(so.c_str(), RTLD_NOW | RTLD_LOCAL);
  REQUIRE_MESSAGE(lib.handle != nullptr, dlerror());
  lib.init = reinterpret_cast<InitFn>(dlsym(lib.handle, (prefix + "_init").c_str()));
  lib.step = reinterpret_cast<StepFn>(dlsym(lib.handle, (prefix + "_step").c_str()));
  REQUIRE((lib.init != nullptr));
  REQUIRE((lib.step != nullptr));

  // ddtune's own sampled run, and the inputs the controller saw at each sample.
  std::vector<ExportRow> own;
  std::string inputs;
  const long hold = std::lround(sc.controller.period / sc.sim.dt);
  long saturated = 0;
  const RolloutStatus st_own = rollout_observed(sc, g, [&](const Sample<double>& s) {
    own.push_back({s.X, s.u.V_r, s.u.V_l});
    if (s.k % hold == 0) {
      char line[400];
      std::snprintf(line, sizeof line, "%a %a %a %a %a %a %a %a %a %a\n", s.target.x, s.target.y, s.target.vx,
                    s.target.vy, s.X[kX], s.X[kY], s.X[kPhi], s.X[kV], s.X[kOmega], sc.controller.period);
      inputs += line;
      saturated += std::abs(s.u.V_cmd_r) > sc.motor.V_max || std::abs(s.u.V_cmd_l) > sc.motor.V_max;
    }
  });
  REQUIRE(!st_own.diverged);
  REQUIRE(own.size() == static_cast<std::size_t>(sc.sim.steps() + 1));

  // The C controller in closed loop with the plant.
  std::vector<ExportRow> ext;
  CState state{0, 0};
  long samples = 0, mismatches = 0;
  const RolloutStatus st_ext = rollout_sampled_observed(
      sc, g,
      [&](long k, const State<double>& X, const TargetSample& tg, detail::Held<double>& held) {
        const CTarget t{tg.x, tg.y, tg.vx, tg.vy};
        const CMeas m{X[kX], X[kY], X[kPhi], X[kV], X[kOmega]};
        if (k == 0) lib.init(&state, &t, &m);
        const COut v = lib.step(&state, &t, &m, sc.controller.period);
        mismatches += !bits_equal(v.V_r, held.V_r) || !bits_equal(v.V_l, held.V_l);
        ++samples;
        held.V_r = v.V_r;  // the plant sees the C controller's voltages
        held.V_l = v.V_l;
      },
      [&](const Sample<double>& s) { ext.push_back({s.X, s.u.V_r, s.u.V_l}); });
  CHECK(!st_ext.diverged);
  CHECK(samples == sc.sim.steps() / hold + 1);
  CHECK(mismatches == 0);
  REQUIRE(ext.size() == own.size());
  long differing = 0;
  for (std::size_t i = 0; i < own.size(); ++i) {
    bool same = bits_equal(own[i].V_r, ext[i].V_r) && bits_equal(own[i].V_l, ext[i].V_l);
    for (int j = 0; j < kStateSize; ++j) same = same && bits_equal(own[i].X[j], ext[i].X[j]);
    differing += !same;
  }
  CHECK(differing == 0);
  runs.push_back(own);
  MESSAGE(c.name << ": " << samples << " samples, " << saturated << " saturated, bit-identical rows "
                 << own.size() - static_cast<std::size_t>(differing) << " of " << own.size());

  // Under UBSan, in a harness that replays the recorded inputs (the true
  // states: not for a deployed case, whose controller reads noisy ones).
  if (index % 3 == 0 && c.deployment.is_null()) {
    const std::string harness = tmp.write(prefix + "_main.c",
                                          "#include <stdio.h>\n#include \"" + prefix + ".h\"\n"
                                          "int main(void) {\n  " + prefix + "_target t;\n  " + prefix +
                                          "_measurement m;\n  " + prefix + "_state s;\n  " + prefix +
                                          "_output o;\n  double dt;\n  int first = 1;\n"
                                          "  while (scanf(\"%la %la %la %la %la %la %la %la %la %la\", &t.x, &t.y, "
                                          "&t.vx, &t.vy, &m.x, &m.y, &m.phi, &m.v, &m.omega, &dt) == 10) {\n"
                                          "    if (first) " + prefix + "_init(&s, &t, &m);\n    first = 0;\n"
                                          "    o = " + prefix + "_step(&s, &t, &m, dt);\n"
                                          "    printf(\"%a %a\\n\", o.V_r, o.V_l);\n  }\n  return 0;\n}\n")
                                    .string();
    const std::string exe = (tmp.path / (prefix + "_ubsan")).string();
    const std::string e2 = compile(tmp, std::string(kCFlags) + " -O1 -fsanitize=undefined -fno-sanitize-recover=all -o " +
                                            quoted(exe) + " " + quoted(src) + " " + quoted(harness) + " -lm");
    REQUIRE_MESSAGE(e2.empty(), e2);
    const std::string in = tmp.write(prefix + "_in.txt", inputs).string();
    const std::string out = (tmp.path / (prefix + "_out.txt")).string(), log = (tmp.path / "ubsan.log").string();
    const int rc = std::system((quoted(exe) + " <" + quoted(in) + " >" + quoted(out) + " 2>" + quoted(log)).c_str());
    CHECK_MESSAGE(rc == 0, slurp(log));
    CHECK(slurp(log).empty());
    std::istringstream lines(slurp(out));
    long k = 0, bad = 0, n = 0;
    std::string a, b;
    while (lines >> a >> b) {
      const ExportRow& r = own[static_cast<std::size_t>(k)];
      bad += !bits_equal(std::strtod(a.c_str(), nullptr), r.V_r) || !bits_equal(std::strtod(b.c_str(), nullptr), r.V_l);
      k += hold;
      ++n;
    }
    CHECK(n == samples);
    CHECK(bad == 0);
  }
}

json b_of(json g) {
  g["anti_windup"] = "clamp";
  g["integrator_init"] = "derivative_consistent";
  return g;
}

bool differ(const std::vector<ExportRow>& a, const std::vector<ExportRow>& b) {
  for (std::size_t i = 0; i < std::min(a.size(), b.size()); ++i)
    for (int j = 0; j < kStateSize; ++j)
      if (!bits_equal(a[i].X[j], b[i].X[j])) return true;
  return a.size() != b.size();
}

}  // namespace

TEST_CASE("export: the generated C controller reproduces the sampled run bit for bit") {
  if (!have_cc()) {
    MESSAGE("no C compiler (cc) found: the generated-code test is skipped");
    return;
  }
  TempDir tmp("export_bits");
  const json paper = {{"K1", 0.03}, {"K2", 6}, {"K3", 10}, {"K4", 0.1}, {"KP_tau", 3}, {"KI_tau", 0.7}};
  const json brisk = {{"K1", 0.8}, {"K2", 1.7}, {"K3", 0.9}, {"K4", 0.23}, {"KP_tau", 7.5}, {"KI_tau", 4.1}};
  const json near = {{"type", "stationary"}, {"position", {2.5, -1.5}}};
  const json circle = {{"type", "circle"}, {"position", nullptr}, {"center", {-1.0, 2.0}}, {"radius", 1.5}, {"rate", 0.8}, {"phase", -1.2}};
  int index = 0;
  std::vector<std::vector<ExportRow>> runs;
  // Every anti-windup mode and both initialisations, on two gain sets, targets and rates.
  for (const char* init : {"zero", "derivative_consistent"}) {
    for (const char* aw : {"none", "clamp", "back_calculation"}) {
      json a = paper;
      a["anti_windup"] = aw;
      a["integrator_init"] = init;
      a["K_aw"] = 0.7;
      run_case(tmp, {std::string("paper gains, stationary, 1 kHz, ") + aw + ", " + init, a, near, 0.001, false, 2.5},
               index++, runs);
      json b = brisk;
      b["anti_windup"] = aw;
      b["integrator_init"] = init;
      run_case(tmp, {std::string("brisk gains, circle, 200 Hz, ") + aw + ", " + init, b, circle, 0.005, false, 3.0},
               index++, runs);
    }
  }
  // The options change the run (so matching each is not matching one):
  // runs[2 * (3 i + a) + t] for init i, anti-windup a, gain set/target t.
  for (int t = 0; t < 2; ++t) {
    for (int i = 0; i < 2; ++i) {
      CHECK(differ(runs[static_cast<std::size_t>(2 * (3 * i + 0) + t)], runs[static_cast<std::size_t>(2 * (3 * i + 1) + t)]));
      CHECK(differ(runs[static_cast<std::size_t>(2 * (3 * i + 0) + t)], runs[static_cast<std::size_t>(2 * (3 * i + 2) + t)]));
      CHECK(differ(runs[static_cast<std::size_t>(2 * (3 * i + 1) + t)], runs[static_cast<std::size_t>(2 * (3 * i + 2) + t)]));
    }
    for (int a = 0; a < 3; ++a)
      CHECK(differ(runs[static_cast<std::size_t>(2 * a + t)], runs[static_cast<std::size_t>(2 * (3 + a) + t)]));
  }
  // The inductive motor (12 RK4 sub-steps per dt) at 100 Hz, and back-calculation with KI_tau = 0.
  json c = brisk;
  c["anti_windup"] = "clamp";
  c["integrator_init"] = "derivative_consistent";
  run_case(tmp, {"brisk gains, inductive motor, 100 Hz, clamp", c, near, 0.01, true, -1.0}, index++, runs);
  json d = brisk;
  d["KI_tau"] = 0;
  d["anti_windup"] = "back_calculation";
  run_case(tmp, {"KI_tau 0, back_calculation, 500 Hz", d, circle, 0.002, false, 0.5}, index++, runs);
  // Deployed (docs/MODEL.md section 6a): the C controller reads the noisy
  // measurements, its voltages reach the motors 7 ms (1.4 periods) late through
  // a 6 A driver limit; the inductive motor at 50 Hz, 20 ms late.
  const json dep = {{"rate_hz", 200}, {"latency_s", 0.007}, {"current_limit", 6}, {"seed", 5}};
  run_case(tmp, {"brisk gains, circle, deployed at 200 Hz, 7 ms late, noisy, 6 A", b_of(brisk), circle, 0.005, false, 0.5, dep},
           index++, runs);
  const json dep50 = {{"rate_hz", 50}};
  run_case(tmp, {"brisk gains, inductive, deployed at 50 Hz, one period late, noisy", b_of(brisk), near, 0.02, true, -1.0, dep50},
           index++, runs);
}

TEST_CASE("export: generated code and parameter files are well formed") {
  Scenario sc = ddtune::test::paper_config({}).scenario;
  ControllerExport e;
  e.gains = {0.5, -2, 1e-7, 6, 3, 0};
  e.options = sc.controller;
  e.options.anti_windup = AntiWindup::kBackCalculation;
  e.robot = "robot */ /* x\n#define";
  e.version = "0.1.0";
  e.date = "2026-12-15";
  const GeneratedCode code = generate_c_controller(e);
  CHECK(code.header.find("#define DDTUNE_CONTROLLER_K2 (-2.0)") != std::string::npos);
  CHECK(code.header.find("#define DDTUNE_CONTROLLER_K3 (1e-07)") != std::string::npos);
  CHECK(code.header.find("#define DDTUNE_CONTROLLER_K_AW (1.0)") != std::string::npos);
  // The free text cannot end the comment or start a line of its own.
  CHECK(code.header.find("robot * / / * x #define") != std::string::npos);
  CHECK(code.source.find("return err; /* KI_tau = 0: no correction */") != std::string::npos);
  CHECK(code.source.find("malloc") == std::string::npos);
  CHECK(code.source.find("static double") != std::string::npos);
  const std::string y = ros2_params_yaml(e, "/robot1/tracker");
  CHECK(y.find("\n\"/robot1/tracker\":\n  ros__parameters:\n    rate_hz: 1000.0\n") != std::string::npos);  // a quoted key
  CHECK(y.find("      K2: -2.0\n") != std::string::npos);
  CHECK(y.find("      KI_tau: 0.0\n") != std::string::npos);
  CHECK(y.find("    anti_windup: \"back_calculation\"\n") != std::string::npos);
  CHECK(c_double(0.1) == "0.1");
  CHECK(c_double(12) == "12.0");
  CHECK(c_double(-0.0) == "-0.0");
  CHECK(is_ros_node_name("/**"));
  CHECK(is_ros_node_name("controller_server"));
  CHECK(!is_ros_node_name("9node"));
  CHECK(!is_ros_node_name("a//b"));
  CHECK(!is_ros_node_name("a b"));
  CHECK(!is_ros_node_name("a:"));
  CHECK(is_c_prefix("my_robot_2"));
  CHECK(!is_c_prefix("My"));
  CHECK(!is_c_prefix("a-b"));
  CHECK(!is_c_prefix(""));
}

namespace {

using ddtune::test::RunResult;
using ddtune::test::run_ddtune;
using ddtune::test::files_in;
using ddtune::test::count_lines;
using ddtune::test::check_bad_input;

// The high-gain set `tune` finds for the paper robot in continuous mode: at
// 1 kHz and below it chatters between the voltage limits.
const json kHighGains = {{"K1", 170.67}, {"K2", 50.89}, {"K3", 10}, {"K4", 10.9}, {"KP_tau", 1.0655}, {"KI_tau", 2.5e-5},
                         {"anti_windup", "clamp"}, {"integrator_init", "derivative_consistent"}};

std::string paper_with(const json& controller) { return json{{"base", "paper"}, {"controller", controller}}.dump(); }

}  // namespace

TEST_CASE("export: the command writes code, parameter files and the report") {
  TempDir tmp("export_cli");
  json ctl = {{"K1", 0.5}, {"K2", 2}, {"K3", 0.8}, {"K4", 0.3}, {"KP_tau", 6}, {"KI_tau", 1.5}, {"anti_windup", "clamp"}};
  const auto cfg = tmp.write("robot.json", paper_with(ctl));
  const std::string args = "export " + quoted(cfg.string()) + " --rate 500 --node-name /robot1/tracker --prefix tracker"
                           " --date 2026-01-02 --no-plots --out ";
  const RunResult r = run_ddtune(tmp, args + quoted((tmp.path / "a").string()));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  for (const char* f : {"tracker.h", "tracker.c", "tracker.yaml", "tracker.json", "export_report.json",
                        "rate_check.json", "rate_check.csv"})
    CHECK(std::filesystem::exists(tmp.path / "a" / f));
  const std::string yaml = slurp(tmp.path / "a" / "tracker.yaml");
  CHECK(yaml.find("\n\"/robot1/tracker\":\n  ros__parameters:\n    rate_hz: 500.0\n    period_s: 0.002\n") != std::string::npos);
  CHECK(yaml.find("      K1: 0.5\n") != std::string::npos);
  CHECK(yaml.find("on 2026-01-02") != std::string::npos);
  const std::string h = slurp(tmp.path / "a" / "tracker.h");
  CHECK(h.find("#define TRACKER_Z_STEPS (2)") != std::string::npos);
  CHECK(h.find("#define TRACKER_KP_TAU (6.0)") != std::string::npos);
  CHECK(h.find("anti_windup clamp") != std::string::npos);
  const json plain = json::parse(slurp(tmp.path / "a" / "tracker.json"));
  CHECK(plain.at("gains").at("K4").get<double>() == 0.3);
  CHECK(plain.at("node_name") == "/robot1/tracker");
  const json rep = json::parse(slurp(tmp.path / "a" / "export_report.json"));
  CHECK(rep.at("rate_hz").get<double>() == 500);
  CHECK(rep.at("peak_command").get<double>() > 0);
  CHECK(rep.at("saturated_fraction").get<double>() >= 0);
  CHECK(rep.at("passes_at_rate").is_boolean());
  CHECK(rep.at("at_rate").at("rate_hz").get<double>() == 500);
  CHECK(rep.at("rate_check").at("rates").size() == 5);  // 500 is in the default list
  CHECK(rep.at("rate_check").contains("lowest_passing_rate_hz"));
  // Deterministic: a second run writes the same files.
  REQUIRE(run_ddtune(tmp, args + quoted((tmp.path / "b").string())).status == 0);
  for (const char* f : {"tracker.h", "tracker.c", "tracker.yaml", "tracker.json", "export_report.json"})
    CHECK(slurp(tmp.path / "a" / f) == slurp(tmp.path / "b" / f));
  // --gains takes the gains of a tuning.json over the config's.
  const auto tj = tmp.write("tuning.json", json{{"gains", {{"K1", 0.25}, {"K2", 2}, {"K3", 0.8}, {"K4", 0.3},
                                                           {"KP_tau", 6}, {"KI_tau", 1.5}}}}.dump());
  REQUIRE(run_ddtune(tmp, args + quoted((tmp.path / "g").string()) + " --gains " + quoted(tj.string())).status == 0);
  CHECK(slurp(tmp.path / "g" / "tracker.h").find("#define TRACKER_K1 (0.25)") != std::string::npos);
  CHECK(json::parse(slurp(tmp.path / "g" / "export_report.json")).at("gains").at("K1").get<double>() == 0.25);
  // The written code compiles as plain C99.
  if (have_cc()) {
    const std::string err = compile(tmp, std::string(kCFlags) + " -c -o " + quoted((tmp.path / "t.o").string()) + " " +
                                             quoted((tmp.path / "a" / "tracker.c").string()));
    CHECK_MESSAGE(err.empty(), err);
  }
  // The inductive motor from an idealised (continuous) configuration: the
  // export reproduces the run sampled at --rate, whose fast states take 3
  // exponential sub-steps (docs/MODEL.md section 8), not the continuous run's 12.
  const auto ind = tmp.write("inductive.json", json{{"base", "paper"}, {"controller", ctl}, {"deployment", "ideal"},
                                                    {"motor", {{"inductance", true}}}}.dump());
  const std::string ind_args = "export " + quoted(ind.string()) + " --rate 500 --prefix tracker --no-plots --out ";
  REQUIRE(run_ddtune(tmp, ind_args + quoted((tmp.path / "i").string())).status == 0);
  CHECK(slurp(tmp.path / "i" / "tracker.h").find("#define TRACKER_Z_SUBSTEPS (3)") != std::string::npos);
}

TEST_CASE("export: warns when the gains saturate or fail at the rate; rate-check finds the lowest rate") {
  TempDir tmp("export_warn");
  // Gains tuned for the idealised continuous controller, checked sampled (no latency, no noise).
  json ideal = json::parse(paper_with(kHighGains));
  ideal["deployment"] = "ideal";
  const auto cfg = tmp.write("robot.json", ideal.dump());
  const RunResult r = run_ddtune(tmp, "export " + quoted(cfg.string()) + " --rate 100 --rates 1000,100 --no-plots --date 2026-01-02 --out " +
                                          quoted((tmp.path / "w").string()));
  INFO("stderr was: " << r.err);
  CHECK(r.status == 0);
  CHECK(r.err.find("export: warning: the gains saturate the motors most of the time at 100 Hz") != std::string::npos);
  CHECK(r.err.find("export: warning: the gains fail requirements at 100 Hz and at every checked rate") != std::string::npos);
  const json rep = json::parse(slurp(tmp.path / "w" / "export_report.json"));
  CHECK(rep.at("warnings").size() == 2);
  CHECK(!rep.at("passes_at_rate").get<bool>());
  CHECK(rep.at("rate_check").at("configured").at("requirements_pass").get<bool>());

  // With a finer simulation step the same gains pass from 2 kHz up.
  const auto fine = tmp.write("fine.json", json{{"base", "robot.json"}, {"simulation", {{"dt", 0.0001}}}}.dump());
  const RunResult rc = run_ddtune(tmp, "rate-check " + quoted(fine.string()) + " --rates 5000,2000,1000 --no-plots --out " +
                                           quoted((tmp.path / "rc").string()));
  INFO("stderr was: " << rc.err);
  CHECK(rc.status == 0);
  const json j = json::parse(slurp(tmp.path / "rc" / "rate_check.json"));
  CHECK(j.at("lowest_passing_rate_hz").get<double>() == 2000);
  CHECK(!j.at("all_rates_pass").get<bool>());
  REQUIRE(j.at("rates").size() == 3);
  CHECK(j.at("rates")[0].at("requirements_pass").get<bool>());
  CHECK(!j.at("rates")[2].at("requirements_pass").get<bool>());
  CHECK(j.at("rates")[2].at("worst_saturation_fraction").get<double>() > 0.9);
  CHECK(slurp(tmp.path / "rc" / "rate_check.csv").rfind("rate_hz,period_s,cost,requirements_pass,worst_saturation_fraction\n1000,0.001,", 0) == 0);
}

TEST_CASE("export and rate-check: bad options exit 2 with one line naming the option") {
  TempDir tmp("export_bad");
  const auto cfg = tmp.write("robot.json", paper_with(kHighGains));
  const std::filesystem::path out = tmp.path / "out";
  const std::string c = quoted(cfg.string()), o = " --out " + quoted(out.string());
  check_bad_input(run_ddtune(tmp, "export " + c + " --rate 333" + o), "error: --rate: rate 333 Hz: period ", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --rate -5" + o), "error: --rate: must be in (0, 1e6] Hz", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --rates 1000,abc" + o), "error: --rates: must be a comma-separated", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --rates 1000,1000" + o), "error: --rates: rate 1000 Hz is given twice", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --node-name 'my node'" + o), "error: --node-name: must be a ROS 2 node name", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --prefix Ctl" + o), "error: --prefix: must match", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --prefix _ctl" + o), "error: --prefix: must match", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --prefix math" + o), "error: --prefix: \"math\" is taken: it is a C standard header's name", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --prefix export_report" + o), "error: --prefix: \"export_report\" is taken: export writes", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --prefix rate_check" + o), "error: --prefix: \"rate_check\" is taken", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --rate 1e-320" + o), "error: --rate: rate 1e-320 Hz is too low", out);
  check_bad_input(run_ddtune(tmp, "export " + c + " --date 2026-13-01" + o), "error: --date: must be a date", out);
  check_bad_input(run_ddtune(tmp, "rate-check " + c + " --rates 0" + o), "error: --rates: each rate must be in (0, 1e6] Hz", out);
  check_bad_input(run_ddtune(tmp, "rate-check " + c + " --rates 300" + o), "error: --rates: rate 300 Hz: period ", out);
}

TEST_CASE("tune --rate tunes the sampled controller and says so in tuned_config.json; tune checks the rates") {
  TempDir tmp("tune_rate");
  const auto cfg = tmp.write("c.json", R"({"base": "paper", "tuning": {
    "scenarios": [{"name": "line", "simulation": {"duration": 3, "dt": 0.001},
                   "target": {"type": "line", "start": [0, 1], "speed": 0.5, "heading": 0},
                   "terms": {"rms_error": 1, "control_effort": 0.01}}],
    "method": "LN_BOBYQA", "budget": 30}})");
  const RunResult r = run_ddtune(tmp, "tune " + quoted(cfg.string()) + " --rate 200 --out " + quoted((tmp.path / "t").string()));
  INFO("stderr was: " << r.err);
  REQUIRE(r.status == 0);
  // The deployment it was tuned for is written out in full: 200 Hz, one period late, the default noise.
  const json tc = json::parse(slurp(tmp.path / "t" / "tuned_config.json"));
  CHECK(tc.at("deployment").at("rate_hz").get<double>() == 200);
  CHECK(tc.at("deployment").at("latency_s").get<double>() == 1.0 / 200);
  CHECK(tc.at("deployment").at("noise").at("position").get<double>() == 0.002);
  CHECK(!tc.at("controller").contains("mode"));
  const json t = json::parse(slurp(tmp.path / "t" / "tuning.json"));
  CHECK(t.at("rate_check").at("tuned_for").get<double>() == 200);
  std::vector<double> rates;
  for (const auto& p : t.at("rate_check").at("rates")) rates.push_back(p.at("rate_hz").get<double>());
  CHECK(rates == std::vector<double>{1000, 500, 200, 100, 50});
  CHECK(r.err.find("tune: with the controller sampled (1000, 500, 200, 100, 50 Hz checked)") != std::string::npos);
  // At the rate it was tuned for, the check is the tuning's own requirements check.
  CHECK(t.at("rate_check").at("rates")[2].at("requirements_pass") == t.at("requirements_pass"));
  // A fresh run with a journal says nothing of replaying.
  CHECK(r.err.find("replayed") == std::string::npos);
  // The tuned cost is that of the sampled problem: rate-check of the same
  // config and the tuned gains at 200 Hz gives the same bits.
  const RunResult rc = run_ddtune(tmp, "rate-check " + quoted(cfg.string()) + " --gains " +
                                           quoted((tmp.path / "t" / "tuning.json").string()) +
                                           " --rates 200 --no-plots --out " + quoted((tmp.path / "rc").string()));
  REQUIRE(rc.status == 0);
  const json j = json::parse(slurp(tmp.path / "rc" / "rate_check.json"));
  CHECK(j.at("rates")[0].at("cost").get<double>() == t.at("cost").get<double>());

  const std::filesystem::path out = tmp.path / "bad";
  check_bad_input(run_ddtune(tmp, "tune " + quoted(cfg.string()) + " --rate 333 --out " + quoted(out.string())),
            "error: --rate: rate 333 Hz: period ", out);
  check_bad_input(run_ddtune(tmp, "tune " + quoted(cfg.string()) + " --rate 0 --out " + quoted(out.string())),
            "error: --rate: must be in (0, 1e6] Hz", out);
}

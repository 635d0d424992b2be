// `ddtune export CONFIG.json`: from tuned gains to a running robot (docs/DEPLOY.md):
// C99 controller code, ROS 2 parameter file, plain JSON and an export report
// with the saturation and rate check.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <ctime>
#include <optional>
#include <stdexcept>
#include <string>

#include "core/rollout.h"
#include "experiments/cli/commands.h"
#include "experiments/config/safe_text.h"
#include "experiments/deploy/c_export.h"
#include "experiments/deploy/rate_check.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/studies/verdict.h"
#include "experiments/io/provenance.h"
#include "experiments/report/reports.h"
#include "experiments/studies/sensitivity_report.h"

namespace ddtune {

namespace {

using nlohmann::ordered_json;

struct ExportOpts : CommonOptions {
  std::string gains, rates = "1000,500,200,100,50", node_name = "ddtune_controller", prefix = "ddtune_controller", date;
  std::optional<double> rate;  // none: the config's
};

// A calendar date YYYY-MM-DD of the Gregorian calendar in the years 1970..9999:
// the month's own length, 29 February only in leap years.
bool is_date(const std::string& d) {
  if (d.size() != 10 || d[4] != '-' || d[7] != '-') return false;
  for (std::size_t i : {0, 1, 2, 3, 5, 6, 8, 9})
    if (d[i] < '0' || d[i] > '9') return false;
  const int year = std::stoi(d.substr(0, 4)), month = std::stoi(d.substr(5, 2)), day = std::stoi(d.substr(8, 2));
  if (year < 1970 || month < 1 || month > 12 || day < 1) return false;
  const bool leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
  constexpr int kDays[12] = {31, 28, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  return day <= kDays[month - 1] + (month == 2 && leap ? 1 : 0);
}

// A number export writes (in a comment, the report or on stderr) must be
// finite: a NaN or inf there means a degenerate problem that validation did
// not catch. Refused before anything is published (exit 1).
double finite_or_fail(double x, const std::string& what) {
  if (!std::isfinite(x))
    throw std::runtime_error("export: " + what + " is not a finite number (" + std::string(std::isnan(x) ? "NaN" : "infinite") +
                             "); nothing written");
  return x;
}

// --date, else the UTC date of SOURCE_DATE_EPOCH (reproducible builds), else today's.
std::string export_date(const std::string& given) {
  if (!given.empty()) {
    if (!is_date(given))
      throw ConfigError("--date", "must be a date YYYY-MM-DD, a calendar date in the years 1970 to 9999, not \"" +
                                      printable(given) + "\"");
    return given;
  }
  return utc_now("%Y-%m-%d");
}

// --prefix and --node-name: C identifiers and file names the export can use.
void check_export_names(const ExportOpts& o) {
  if (!is_c_prefix(o.prefix) || o.prefix[0] == '_')
    throw ConfigError("--prefix", "must match [a-z][a-z0-9_]{0,39}, not \"" + printable(o.prefix) + "\"");
  // The export's own files, and the C standard library's headers (a generated
  // math.h beside the code would shadow <math.h> on the include path).
  for (const char* taken : {"export_report", "rate_check", "assert", "complex", "ctype", "errno", "fenv", "float",
                            "inttypes", "iso646", "limits", "locale", "math", "setjmp", "signal", "stdalign",
                            "stdarg", "stdatomic", "stdbool", "stddef", "stdint", "stdio", "stdlib", "stdnoreturn",
                            "string", "tgmath", "threads", "time", "uchar", "wchar", "wctype"})
    if (o.prefix == taken)
      throw ConfigError("--prefix", "\"" + o.prefix + "\" is taken: " +
                                        (o.prefix == "export_report" || o.prefix == "rate_check"
                                             ? "export writes a file of that name"
                                             : "it is a C standard header's name"));
  if (!is_ros_node_name(o.node_name))
    throw ConfigError("--node-name", "must be a ROS 2 node name ([A-Za-z_][A-Za-z0-9_]*, optionally /namespace/ "
                                     "before it) or /**, not \"" + printable(o.node_name) + "\"");
}

// The controller's rate: --rate, else the configured sampling period's, else 1 / dt.
double export_rate(const ExportOpts& o, const Config& cfg, const Scenario& first) {
  if (!o.rate) {
    const bool sampled = cfg.scenario.controller.mode == ControllerMode::kSampled;
    return 1.0 / (sampled && cfg.scenario.controller.period > 0 ? cfg.scenario.controller.period : first.sim.dt);
  }
  const double rate = *o.rate;
  if (!(std::isfinite(rate) && rate > 0 && rate <= 1e6)) throw ConfigError("--rate", "must be in (0, 1e6] Hz");
  return rate;
}

// What the generated files say of themselves: gains, options, rate, the robot, the cost.
ControllerExport controller_export(const ExportOpts& o, const Config& cfg, const TuningSetup& setup, const Gains& g,
                                   double rate, const std::string& date, const RateCheck& rc, const RatePoint& at) {
  const Scenario& first = setup.problem.scenarios.front().scenario;
  ControllerExport e;
  e.prefix = o.prefix;
  e.gains = g;
  e.options = first.controller;
  e.V_max = first.motor.V_max;
  e.rate_hz = rate;
  e.z_steps = std::lround((1.0 / rate) / first.sim.dt);
  // The sub-steps of the run the export reproduces: the scenario sampled at `rate`
  // (the continuous configured one may take classical sub-steps where the sampled
  // one takes exponential ones; core/rollout.h).
  e.substeps = substeps_per_step(sampled_problem(setup.problem, rate, "--rate").scenarios.front().scenario);
  e.version = DDTUNE_VERSION;
  e.date = date;
  const RobotParams& rb = first.robot;
  // The description's first sentence (at most 120 characters), then the robot's size.
  std::string desc = cfg.description.substr(0, cfg.description.find(". "));
  if (desc.size() > 120) desc = desc.substr(0, 117) + "...";
  e.robot = (desc.empty() ? std::string() : desc + "; ") + "m_body " +
            format_double(rb.m_body) + " kg, wheel radius " + format_double(rb.wheel_radius) + " m, half track " +
            format_double(rb.half_track) + " m, V_max " + format_double(first.motor.V_max) + " V";
  char cost[200];
  std::snprintf(cost, sizeof cost, "tuning-problem cost %.6g as configured, %.6g sampled at %g Hz (%zu scenarios)",
                finite_or_fail(rc.configured.eval.cost, "the tuning-problem cost as configured"),
                finite_or_fail(at.eval.cost, "the tuning-problem cost at " + format_double(rate) + " Hz"), rate,
                setup.problem.scenarios.size());
  finite_or_fail(e.V_max, "V_max");
  e.cost = cost;
  e.deployment = describe_deployment(cfg);
  return e;
}

// The warnings of the rate check at the export's rate, after `warnings`' own.
void rate_warnings(double rate, double sat, const RateCheck& rc, const RatePoint& at, std::vector<std::string>& warnings) {
  if (sat > 0.5) {
    char w[200];
    std::snprintf(w, sizeof w, "the gains saturate the motors most of the time at %g Hz (%.0f %% of a run)", rate,
                  100 * sat);
    warnings.push_back(w);
  }
  if (!at.pass) {
    char w[240];
    if (rc.lowest_passing_rate_hz)
      std::snprintf(w, sizeof w, "the gains fail requirements at %g Hz; they pass from %g Hz up", rate,
                    *rc.lowest_passing_rate_hz);
    else
      std::snprintf(w, sizeof w, "the gains fail requirements at %g Hz and at every checked rate", rate);
    warnings.push_back(w);
  }
}

// PREFIX.json: the generated controller's parameters, for a program that reads JSON.
ordered_json plain_json(const ControllerExport& e, const ExportOpts& o, const Config& cfg, const std::string& date) {
  ordered_json plain;
  plain["generator"] = std::string("ddtune ") + DDTUNE_VERSION + " export";
  plain["date"] = date;
  plain["robot"] = e.robot;
  plain["cost"] = e.cost;
  plain["node_name"] = o.node_name;
  plain["rate_hz"] = e.rate_hz;
  plain["period_s"] = 1.0 / e.rate_hz;
  plain["deployment"] = deployment_to_json(cfg.scenario);
  plain["gains"] = to_json(e.gains);
  plain["limits"] = {{"V_max", e.V_max}};
  plain["heading_gate_radius"] = e.options.heading_gate_radius;
  plain["anti_windup"] = enum_name(e.options.anti_windup);
  plain["K_aw"] = e.options.K_aw;
  plain["integrator_init"] = enum_name(e.options.integrator_init);
  plain["integrator_steps"] = {{"z_steps", e.z_steps}, {"substeps", e.substeps}};
  return plain;
}

// export_report.json (docs/export_report.schema.json).
ordered_json export_report_json(const ExportOpts& o, const Config& cfg, const TuningSetup& setup, const Gains& g,
                                double rate, const std::string& date, const RateCheck& rc, const RatePoint& at,
                                double sat, const std::vector<std::string>& warnings) {
  ordered_json report;
  report["generator"] = std::string("ddtune ") + DDTUNE_VERSION + " export";
  report["date"] = date;
  report["node_name"] = o.node_name;
  report["prefix"] = o.prefix;
  report["files"] = {o.prefix + ".h", o.prefix + ".c", o.prefix + ".yaml", o.prefix + ".json"};
  report["rate_hz"] = rate;
  report["period_s"] = 1.0 / rate;
  report["deployment"] = deployment_to_json(cfg.scenario);
  report["gains"] = to_json(g);
  report["peak_command"] = rate_point_to_json(at, setup.problem)["peak_command"];
  report["saturated_fraction"] = sat;
  report["passes_at_rate"] = at.pass;
  report["at_rate"] = rate_point_to_json(at, setup.problem);
  report["rate_check"] = rate_check_to_json(rc, setup.problem, g);
  report["warnings"] = warnings;
  report["provenance"] = provenance("export_report", &cfg);
  return report;
}

int run_export(const ExportOpts& o) {
  const Config cfg = load_tuning_config(o.config);
  if (cfg.scenario.controller.law != ControlLaw::kNlpid)
    throw ConfigError("/controller/law", "export generates the paper's NL-PID only (controller.law nlpid)");
  const TuningSetup setup = parse_tuning(cfg);
  const Gains g = o.gains.empty() ? cfg.gains : gains_from_tuning_json(o.gains, cfg.gains);
  check_export_names(o);
  const std::string date = export_date(o.date);
  const Scenario& first = setup.problem.scenarios.front().scenario;
  const double rate = export_rate(o, cfg, first);
  std::vector<std::string> warnings;
  if (o.rate && cfg.scenario.deployment && std::abs(rate - cfg.scenario.deployment->rate_hz) > 1e-9 * rate)
    warnings.push_back("--rate " + format_double(rate) + " Hz differs from the deployment's " +
                       format_double(cfg.scenario.deployment->rate_hz) +
                       " Hz the gains were tuned for: the rate check below is at --rate, one period late");
  std::vector<double> rates = parse_rates(o.rates, "--rates");
  sampled_problem(setup.problem, rate, "--rate");  // the requested rate's error names --rate
  if (std::find(rates.begin(), rates.end(), rate) == rates.end()) rates.push_back(rate);
  for (double r : rates) sampled_problem(setup.problem, r, "--rates");
  OutputSet out(o.out, "--out",
                {o.prefix + ".h", o.prefix + ".c", o.prefix + ".yaml", o.prefix + ".json", "export_report.json"});

  std::fprintf(stderr, "export: %g Hz, %zu scenarios and %zu requirements for the rate check at %zu rates\n", rate,
               setup.problem.scenarios.size(), setup.requirements.size(), rates.size());
  const RateCheck rc = rate_check(setup, g, rates, "--rates");
  const RatePoint* at = nullptr;
  for (const RatePoint& p : rc.rates)
    if (*p.rate_hz == rate) at = &p;
  ControllerExport e = controller_export(o, cfg, setup, g, rate, date, rc, *at);
  const double sat = finite_or_fail(worst_saturation(*at), "the saturated fraction");
  for (const RatePoint& p : rc.rates)
    finite_or_fail(p.eval.cost, "a tuning-problem cost of the rate check");
  const ordered_json peak = rate_point_to_json(*at, setup.problem)["peak_command"];
  if (!peak.is_null()) finite_or_fail(peak.get<double>(), "the peak command");
  rate_warnings(rate, sat, rc, *at, warnings);
  if (!at->pass)
    e.verdict = "FAIL: the gains fail the tuning problem's requirements at " + format_double(rate) + " Hz (" +
                describe_deployment(cfg) + "); see export_report.json";

  const GeneratedCode code = generate_c_controller(e);
  out.write(o.prefix + ".h", code.header);
  out.write(o.prefix + ".c", code.source);
  out.write(o.prefix + ".yaml", ros2_params_yaml(e, o.node_name));
  out.write(o.prefix + ".json", plain_json(e, o, cfg, date).dump(2) + "\n");
  const GainsVerdict verdict = judge_gains(cfg, setup, g);
  ordered_json report = export_report_json(o, cfg, setup, g, rate, date, rc, *at, sat, warnings);
  report["verdict"] = to_json(verdict);
  out.write("export_report.json", report.dump(2) + "\n");
  write_rate_check(out.staging(), rc, setup.problem, g, cfg, o.no_plots, to_json(verdict));
  out.commit();

  std::fprintf(stderr, "export: at %g Hz: cost %.6g, requirements %s, peak command %.4g V, saturated %.1f %%\n", rate,
               at->eval.cost, at->pass ? "pass" : "FAIL", report["peak_command"].is_null() ? NAN : report["peak_command"].get<double>(),
               100 * sat);
  if (rc.lowest_passing_rate_hz) std::fprintf(stderr, "export: lowest passing rate %g Hz\n", *rc.lowest_passing_rate_hz);
  std::fprintf(stderr, "export: wrote %s/%s.{h,c,yaml,json} and export_report.json\n", o.out.c_str(), o.prefix.c_str());
  for (const std::string& w : warnings) std::fprintf(stderr, "export: warning: %s\n", w.c_str());
  print_verdict("export", verdict.text);
  return 0;
}

}  // namespace

void register_export(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<ExportOpts>();
  auto* sub = register_command(
      app, cmds, "export",
      "From tuned gains to a running robot: write a dependency-free C99 controller (PREFIX.h, PREFIX.c; the sampled "
      "controller of docs/MODEL.md section 6), a ROS 2 parameter file (PREFIX.yaml), a plain PREFIX.json and "
      "export_report.json with the saturation and rate check (docs/DEPLOY.md)",
      {.config = kTunedConfigHelp,
       .no_plots = "skip the gnuplot figure of the rate check",
       .report = false,
       .quiet = false},
      o, run_export);
  sub->add_option("--gains", o->gains, "export the gains of this tuning.json (or staircase.json) instead of the config's");
  sub->add_option_function<double>("--rate", [o](const double& v) { o->rate = v; },
                  "controller rate the code runs at [Hz] (default: the config's controller.period in sampled mode, "
                  "else 1 / simulation.dt); 1/rate must be a whole multiple of simulation.dt");
  sub->add_option("--rates", o->rates, "rates of the rate check [Hz], comma-separated (--rate is added)")
      ->capture_default_str();
  sub->add_option("--node-name", o->node_name, "ROS 2 node name, the top key of PREFIX.yaml")->capture_default_str();
  sub->add_option("--prefix", o->prefix, "file name stem and C identifier prefix, [a-z][a-z0-9_]{0,39}, not a C standard header's name")
      ->capture_default_str();
  sub->add_option("--date", o->date,
                  "date YYYY-MM-DD written into the files (default: SOURCE_DATE_EPOCH's UTC date, else today's)")
      ->check(CLI::Validator([](std::string& s) { return s.empty() ? std::string("--date: must be a date YYYY-MM-DD, not empty") : std::string(); },
                             "YYYY-MM-DD"));
}

}  // namespace ddtune

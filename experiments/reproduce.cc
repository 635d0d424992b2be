#include "experiments/reproduce.h"

#include <chrono>
#include <cmath>
#include <cstdarg>
#include <cstdio>
#include <sstream>

#include "core/rollout.h"
#include "experiments/calibration.h"
#include "experiments/comparison.h"
#include "experiments/controller_compare.h"
#include "experiments/config.h"
#include "experiments/output_set.h"
#include "experiments/provenance.h"
#include "experiments/reports.h"
#include "experiments/sensitivity_report.h"
#include "experiments/tuning_config.h"
#include "experiments/figures.h"
#include "experiments/html_report.h"
#include "experiments/interrupt.h"
#include "experiments/output.h"
#include "experiments/simulate.h"
#include "tuner/batch.h"

namespace ddtune {

namespace {
/// Removes every key whose name contains "wall" (measured times), recursively.
void strip_wall(nlohmann::ordered_json& j) {
  if (j.is_object()) {
    for (auto it = j.begin(); it != j.end();) {
      if (it.key().find("wall") != std::string::npos) {
        it = j.erase(it);
      } else {
        strip_wall(it.value());
        ++it;
      }
    }
  } else if (j.is_array()) {
    for (auto& v : j) strip_wall(v);
  }
}
}  // namespace
namespace {

using nlohmann::ordered_json;

class StageProgress {
 public:
  explicit StageProgress(bool quiet) : quiet_(quiet), t0_(std::chrono::steady_clock::now()) {}
  // Each line is a stage boundary: after a SIGINT it throws Interrupted (nothing is published).
  void operator()(const char* fmt, ...) const {
    if (interrupt_requested()) throw Interrupted("reproduce: interrupted: nothing written");
    if (quiet_) return;
    const double t = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0_).count();
    std::fprintf(stderr, "reproduce [%6.1f s] ", t);
    va_list ap;
    va_start(ap, fmt);
    std::vfprintf(stderr, fmt, ap);
    va_end(ap);
    std::fputc('\n', stderr);
  }

 private:
  bool quiet_;
  std::chrono::steady_clock::time_point t0_;
  InterruptScope scope_;
};

Config bundled_experiment(const std::string& name) {
  for (const auto& [key, text] : bundled_profiles())
    if (key == "paper/" + name) return parse_config(resolve_base(parse_json_text(text, key), "."));
  throw std::runtime_error("no bundled experiment " + name);
}

std::string fmt_opt(const std::optional<double>& x, const char* f = "%.3g") {
  if (!x) return "never";
  char buf[64];
  std::snprintf(buf, sizeof buf, f, *x);
  return buf;
}

// The paper's three experiments: simulate, write, draw.
ordered_json paper_experiments(const ReproduceOptions& o, const StageProgress& progress, std::string& table) {
  const std::filesystem::path out = o.out;
  ordered_json all = ordered_json::object();
  table += "| experiment | arrival (0.01 m) | final error [m] | RMS error [m] | peak v [m/s] | peak omega [rad/s] | "
           "peak torque [N m] | saturated | figure |\n|---|---|---|---|---|---|---|---|---|\n";
  for (const std::string name : {"fixed_target", "sine", "zigzag"}) {
    const Config cfg = bundled_experiment(name);
    const SimulationOutput res = run_simulation(cfg);
    write_simulation(out / name, res, cfg);
    bool drawn = false;
    if (!o.no_plots) {
      drawn = draw_figure(paper_figure_script(name + "/trajectory.csv", name, run_figure_title(name, cfg),
                                              cfg.scenario.motor.V_max),
                          out, name, "reproduce");
    }
    progress("paper experiment %-12s arrival %s, final error %.3g m%s", name.c_str(),
             fmt_opt(res.metrics.arrival_time, "%.2f s").c_str(), res.metrics.final_error.value_or(NAN), drawn ? ", figure drawn" : "");
    ordered_json e;
    e["description"] = cfg.description;
    e["config"] = cfg.resolved;
    e["metrics"] = metrics_to_json(res.metrics);
    e["figure"] = drawn ? ordered_json(name + ".png") : ordered_json(nullptr);
    all[name] = e;
    const Metrics& m = res.metrics;
    table += "| " + name + " | " + fmt_opt(m.arrival_time, "%.2f s") + " | " + fmt_opt(m.final_error) + " | " +
             fmt_opt(m.rms_error) + " | " + fmt_opt(m.peak_speed) + " | " + fmt_opt(m.peak_yaw_rate) + " | " +
             fmt_opt(m.peak_torque) + " | " + fmt_opt(100 * m.saturation_fraction, "%.1f %%") + " | " +
             (drawn ? "[" + name + ".png](" + name + ".png)" : "-") + " |\n";
  }
  return all;
}

// The integrator_init check: with the paper's K1..K4, over a log grid of 99
// (KP_tau, KI_tau) pairs, how many runs reach the fixed target within 20 s?
ordered_json integrator_init_check(const StageProgress& progress, std::string& table) {
  const Config base = bundled_experiment("fixed_target");
  std::vector<double> kp, ki;
  for (int i = 0; i < 9; ++i) kp.push_back(0.1 * std::pow(10.0, 3.0 * i / 8.0));   // 0.1 .. 100
  for (int j = 0; j < 11; ++j) ki.push_back(0.01 * std::pow(10.0, 4.0 * j / 10.0)); // 0.01 .. 100
  ordered_json out;
  out["description"] =
      "Fixed target (5, 5), 20 s, paper K1..K4; KP_tau on 9 log-spaced values in [0.1, 100], KI_tau on 11 in "
      "[0.01, 100]; a pair 'arrives' if e_r < 0.01 m at some sample.";
  out["KP_tau"] = kp;
  out["KI_tau"] = ki;
  table += "| integrator_init | pairs that arrive (of 99) | best final error [m] |\n|---|---|---|\n";
  for (const auto& [init, label] : EnumNames<IntegratorInit>::kEntries) {
    Scenario sc = base.scenario;
    sc.controller.integrator_init = init;
    std::vector<Gains> grid;
    for (std::size_t idx = 0; idx < kp.size() * ki.size(); ++idx) {
      grid.push_back(base.gains);
      grid.back().KP_tau = kp[idx / ki.size()];
      grid.back().KI_tau = ki[idx % ki.size()];
    }
    const std::vector<Metrics> metrics = simulate_many(sc, grid);
    int arrived = 0;
    double best = INFINITY;
    ordered_json arrival = ordered_json::array(), final_error = ordered_json::array();
    for (const Metrics& m : metrics) {
      arrived += m.arrival_time ? 1 : 0;
      if (m.final_error) best = std::min(best, *m.final_error);
      arrival.push_back(m.arrival_time ? ordered_json(*m.arrival_time) : ordered_json(nullptr));
      final_error.push_back(m.final_error ? ordered_json(*m.final_error) : ordered_json(nullptr));
    }
    out[label] = {{"arrived", arrived}, {"best_final_error", best}, {"arrival_time", arrival},
                  {"final_error", final_error}};
    char row[160];
    std::snprintf(row, sizeof row, "| %s | %d | %.3g |\n", label, arrived, best);
    table += row;
    progress("integrator_init %-21s %2d of 99 (KP_tau, KI_tau) pairs reach the target", label, arrived);
  }
  return out;
}

// paper_experiments.json and the three experiments' folders.
void write_paper_experiments(const ReproduceOptions& o, const StageProgress& progress, std::string& table_paper,
                             std::string& table_init) {
  ordered_json summary;
  summary["paper_experiments"] = paper_experiments(o, progress, table_paper);
  summary["integrator_init_check"] = integrator_init_check(progress, table_init);
  // Three configurations (each written whole under its experiment), no random numbers.
  summary["provenance"] = provenance("paper_experiments", nullptr);
  write_file_atomic(std::filesystem::path(o.out) / "paper_experiments.json", summary.dump(2) + "\n");
}

}  // namespace

void write_paper_experiments(const ReproduceOptions& o) {
  std::string table_paper, table_init;
  write_paper_experiments(o, StageProgress(o.quiet), table_paper, table_init);
}

ordered_json take_wall_times(ordered_json& comparison, ordered_json& controllers, const Config& cfg,
                             std::uint64_t seed) {
  ordered_json walls;
  walls["methods"] = ordered_json::object();
  for (auto& m : comparison.at("methods")) {
    walls["methods"][m.at("method").get<std::string>()] = {{"wall_time_s", m.at("wall_time_s")},
                                                           {"wall_to_best_s", m.at("wall_to_best_s")}};
    strip_wall(m);
  }
  walls["controllers"] = ordered_json::object();
  for (auto& c : controllers.at("controllers")) {
    walls["controllers"][c.at("law").get<std::string>()] = {{"wall_time_s", c.at("wall_time_s")}};
    strip_wall(c);
  }
  walls["provenance"] = provenance("wall_times", &cfg, seed);
  return walls;
}

int run_reproduce(const ReproduceOptions& o) {
  const StageProgress progress(o.quiet);
  const std::filesystem::path out = o.out;
  OutputSet set(out, "--out");  // every file below goes into it, published together at the end
  if (!o.no_plots && !gnuplot_available()) progress("gnuplot not found: figures are skipped");

  std::string table_paper, table_init;
  write_paper_experiments(o, progress, table_paper, table_init);

  // Calibration of KP_tau, KI_tau against the paper's reported fixed-target run.
  progress("calibration: fitting KP_tau, KI_tau to the paper's fixed-target report (2 x 625 runs + Nelder-Mead)");
  const ordered_json cal = calibrate_to_paper(bundled_experiment("fixed_target"));
  write_file_atomic(out / "calibration.json", cal.dump(2) + "\n");
  std::string table_cal = "| integrator_init | KP_tau | KI_tau | arrival [s] (paper ~13) | peak v [m/s] (2.5) | "
                          "peak omega [rad/s] (1.2) | peak torque [N m] (8) |\n|---|---|---|---|---|---|---|\n";
  for (const char* init : {"zero", "derivative_consistent"}) {
    const ordered_json& c = cal.at(init);
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %.3g | %.3g | %s | %.3g | %.3g | %.3g |\n", init,
                  c.at("KP_tau").get<double>(), c.at("KI_tau").get<double>(),
                  c.at("arrival_time").is_null() ? "never" : fmt_opt(c.at("arrival_time").get<double>(), "%.2f").c_str(),
                  c.at("peak_speed").get<double>(), c.at("peak_yaw_rate").get<double>(),
                  c.at("peak_torque").get<double>());
    table_cal += row;
    progress("calibration: %-21s KP_tau %.3g KI_tau %.3g misfit %.3g", init, c.at("KP_tau").get<double>(),
             c.at("KI_tau").get<double>(), c.at("misfit").get<double>());
  }

  // The staircase and the comparison, on the paper robot and the default tuning problem.
  const Config tcfg = tuning_config_from(nlohmann::json{{"base", "paper"}}, ".");
  TuningSetup setup = parse_tuning(tcfg);
  apply_overrides(setup, {}, &setup.methods);  // every method gets auto's default budget
  progress("staircase: guarded sweeps of the six steps on the paper robot (docs/TUNING.md)");
  const ordered_json stair = write_staircase(tcfg, setup, StaircaseOptions{}, out, o.no_plots);
  std::string table_stair =
      "| sweep | step | tunes | criterion | cost before | cost after | evaluations |\n|---|---|---|---|---|---|---|\n";
  for (const auto& st : stair.at("steps")) {
    std::string gains;
    for (const auto& g : st.at("gains_tuned")) gains += (gains.empty() ? "" : ", ") + g.get<std::string>();
    char row[512];
    std::snprintf(row, sizeof row, "| %d | %d %s | %s | %s | %.4g | %.4g | %ld |\n", st.at("sweep").get<int>(),
                  st.at("step").get<int>(),
                  st.at("title").get<std::string>().c_str(), gains.c_str(),
                  st.at("criterion").get<std::string>().c_str(), st.at("cost_before").get<double>(),
                  st.at("cost_after").get<double>(), st.at("evaluations").get<long>());
    table_stair += row;
  }
  progress("staircase: done, combined cost of its gains %.4g", stair.at("final_cost").get<double>());
  progress("compare: paper gains, staircase and %zu optimisers, budget %ld evaluations each, in parallel "
           "(about 2 min on 2 cores)", setup.methods.size(), setup.options.budget);
  ordered_json cmp = run_comparison(tcfg, setup, out, o.no_plots, "paper");

  // The tracking laws, each tuned with the same method, budget and seed on the
  // same problem (docs/CONTROLLERS.md).
  const std::vector<ControlLaw> laws = {ControlLaw::kNlpid, ControlLaw::kKanayama, ControlLaw::kSamson,
                                        ControlLaw::kFblin};
  progress("controllers: nlpid, kanayama, samson, fblin, each tuned with %s, budget %ld, in parallel",
           setup.options.method.c_str(), setup.options.budget);
  ordered_json ctl = run_controller_comparison(tcfg, setup, laws, out, o.no_plots);
  // Measured times change from run to run: they go to an ignored file, so that
  // results/ changes only when the numbers do.
  const ordered_json walls = take_wall_times(cmp, ctl, tcfg, setup.options.seed);
  write_file_atomic(out / "comparison.json", cmp.dump(2) + "\n");
  write_file_atomic(out / "controllers.json", ctl.dump(2) + "\n");
  std::string table_ctl = "| law | combined cost | requirements | peak voltage [V] | worst saturation fraction |";
  std::string rule = "|---|---|---|---|---|";
  for (const CostScenario& cs : setup.problem.scenarios) {
    table_ctl += " RMS " + cs.name + " [m] |";
    rule += "---|";
  }
  table_ctl += "\n" + rule + "\n";
  for (const auto& c : ctl.at("controllers")) {
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %.4g | %s | %.3g | %.3g |", c.at("law").get<std::string>().c_str(),
                  c.at("cost").get<double>(), c.at("requirements_pass").get<bool>() ? "all pass" : "some fail",
                  c.at("peak_voltage").get<double>(), c.at("worst_saturation_fraction").get<double>());
    table_ctl += row;
    for (const auto& sc : c.at("per_scenario"))
      table_ctl += " " + (sc.at("rms_error").is_number() ? fmt_opt(sc.at("rms_error").get<double>(), "%.3g") : "-") +
                   (sc.at("diverged").get<bool>() ? " (diverged)" : "") + " |";
    table_ctl += "\n";
    progress("controllers: %-9s cost %.4g, requirements %s", c.at("law").get<std::string>().c_str(),
             c.at("cost").get<double>(), c.at("requirements_pass").get<bool>() ? "all pass" : "some fail");
  }
  write_file_atomic(out / "wall_times.json", walls.dump(2) + "\n");
  std::string table_cmp = "| method | combined cost | requirements | evaluations | evaluations to within 1 % of the best |"
                          " K1 | K2 | K3 | K4 | KP_tau | KI_tau |\n|---|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& m : cmp.at("methods")) {
    const auto& g = m.at("gains");
    char row[512];
    const long within = m.at("evaluations_to_within_1pct").get<long>();
    std::snprintf(row, sizeof row, "| %s | %.4g | %s | %ld | %s | %.3g | %.3g | %.3g | %.3g | %.3g | %.3g |\n",
                  m.at("method").get<std::string>().c_str(), m.at("cost").get<double>(),
                  m.at("requirements_pass").get<bool>() ? "all pass" : "some fail",
                  m.at("evaluations").get<long>(), within < 0 ? "never" : std::to_string(within).c_str(),
                  g.at("K1").get<double>(), g.at("K2").get<double>(),
                  g.at("K3").get<double>(), g.at("K4").get<double>(), g.at("KP_tau").get<double>(),
                  g.at("KI_tau").get<double>());
    table_cmp += row;
    progress("compare: %-12s cost %.4g", m.at("method").get<std::string>().c_str(), m.at("cost").get<double>());
  }

  // Tuning a robot that is not the paper's, as a user would: robot and motor only.
  std::string table_own;
  {
    progress("own robot: tune (auto, default budget) the bundled example_heavy robot, robot and motor only");
    const Config ocfg = tuning_config_from(nlohmann::json{{"base", "example_heavy"}}, ".");
    TuningSetup os = parse_tuning(ocfg);
    apply_overrides(os, {});
    const TuneSummary t = tune(os.problem, os.space, os.options);
    const auto req = check_requirements(os.problem, os.requirements, t.evaluation);
    ordered_json j = summary_to_json(t, os.problem);
    // The keys of `ddtune tune`'s tuning.json (docs/tuning.schema.json) but the
    // rate check and the measured times (wall_times.json holds those).
    j["start_gains"] = gains_to_json(os.space.start);
    j["start_cost"] = evaluate(os.problem, os.space.start).cost;
    j["requirements"] = requirements_to_json(req);
    j["requirements_pass"] = all_pass(req);
    j["requirement_margin"] = os.requirement_margin;
    j["warnings"] = t.warnings;
    j["seed"] = os.options.seed;
    j["budget"] = os.options.budget;
    j["problem"] = problem_to_json(os.problem);
    j["provenance"] = provenance("tuning", &ocfg, os.options.seed);
    strip_wall(j);
    make_output_dir(out / "own_robot", "--out");
    write_file_atomic(out / "own_robot" / "tuning.json", j.dump(2) + "\n");
    const ordered_json tuned = tuned_config_json(ocfg, os.problem, t.gains);
    write_file_atomic(out / "own_robot" / "tuned_config.json", tuned.dump(2) + "\n");
    Config run = parse_config(nlohmann::json::parse(tuned.dump()));
    run.scenario.sim.output_every = 10;
    write_file_atomic(out / "own_robot" / "trajectory.csv", run_simulation(run).trajectory_csv);
    if (!o.no_plots)
      draw_figure(paper_figure_script("own_robot/trajectory.csv", "own_robot",
                                      "example_heavy robot (60 kg, 24 V), gains tuned by ddtune tune (auto)",
                                      run.scenario.motor.V_max),
                  out, "own_robot", "reproduce");
    table_own = "Start gains: cost " + fmt_opt(evaluate(os.problem, os.space.start).cost, "%.4g") + "; tuned (" +
                std::to_string(t.evaluations) + " evaluations): cost " + fmt_opt(t.cost, "%.4g") + ", requirements " +
                (all_pass(req) ? "all pass" : "some fail") + ".\n\n```\n" + requirements_table(req) + "```\n";
    progress("own robot: cost %.4g, requirements %s", t.cost, all_pass(req) ? "all pass" : "some fail");
  }

  // Sensitivity of the combined cost at the paper's gains.
  SensitivityOptions so = parse_sensitivity(tcfg, setup.problem);
  so.sobol.base_samples = 512;
  so.global_scenario = 0;  // fixed_target
  progress("sensitivity: local, sweeps, %ld Monte Carlo samples, Sobol (%ld base samples on fixed_target), Morris",
           so.samples, so.sobol.base_samples);
  const ordered_json sens = run_sensitivity(setup, so, tcfg.gains, out, !o.no_plots, &tcfg);
  std::string table_sens = "| gain | elasticity d ln J / d ln k | Sobol first (ln J, fixed target) | Sobol total | Morris mu* |\n"
                           "|---|---|---|---|---|\n";
  for (int i = 0; i < Gains::kSize; ++i) {
    const std::string name = Gains::kNames[static_cast<std::size_t>(i)];
    const auto& sb = sens.at("global").at("sobol").at("indices").at(name);
    char row[256];
    std::snprintf(row, sizeof row, "| %s | %.3g | %.3g [%.3g, %.3g] | %.3g [%.3g, %.3g] | %.3g |\n", name.c_str(),
                  sens.at("local").at("elasticity").at(name).get<double>(), sb.at("first").get<double>(),
                  sb.at("first_interval")[0].get<double>(), sb.at("first_interval")[1].get<double>(),
                  sb.at("total").get<double>(), sb.at("total_interval")[0].get<double>(),
                  sb.at("total_interval")[1].get<double>(),
                  sens.at("global").at("morris").at("effects").at(name).at("mu_star").get<double>());
    table_sens += row;
  }
  const auto& rob = sens.at("robustness");
  char rrow[512];
  std::snprintf(rrow, sizeof rrow,
                "\nRobustness over %ld robot-parameter samples: nominal cost %.4g, mean %.4g, median %.4g, 95 %% "
                "quantile %.4g, worst %.4g, CVaR(%.2g) %.4g, diverged %.1f %%, main driver %s.\n",
                rob.at("samples").get<long>(), rob.at("nominal_cost").get<double>(), rob.at("mean").get<double>(),
                rob.at("quantiles").at("p50").get<double>(), rob.at("quantiles").at("p95").get<double>(),
                rob.at("worst").get<double>(), rob.at("cvar_alpha").get<double>(), rob.at("cvar").get<double>(),
                100 * rob.at("diverged_fraction").get<double>(),
                rob.at("main_driver").is_null() ? "none" : rob.at("main_driver").get<std::string>().c_str());
  table_sens += rrow;
  for (const auto& w : sens.at("local").at("gauss_newton").at("warnings"))
    table_sens += "\n- Gauss-Newton warning: " + w.get<std::string>() + "\n";
  progress("sensitivity: done");

  std::string readme = "# results/\n\nWritten by `build/ddtune reproduce --out results`; do not edit by hand. "
                       "See the top-level README for how to read these numbers against the paper.\n\n";
  readme += "## The paper's experiments\n\n" + table_paper;
  readme += "\n![fixed target](fixed_target.png)\n\n![sine](sine.png)\n\n![zigzag](zigzag.png)\n";
  readme += "\n## Does the robot reach (5, 5) in 20 s with the paper's K1..K4?\n\n" + table_init;
  readme += "\n## Calibration of KP_tau, KI_tau against the paper's report (calibration.json)\n\n" + table_cal;
  readme += "\n## The automated six-step staircase (staircase.json)\n\nGuarded sweeps; combined cost " +
            fmt_opt(stair.at("start_cost").get<double>(), "%.4g") + " at the paper's gains, " +
            fmt_opt(stair.at("final_cost").get<double>(), "%.4g") + " at the staircase's, requirements " +
            (stair.at("requirements_pass").get<bool>() ? "all pass" : "some fail") + ":\n\n```\n" +
            requirements_table(stair.at("requirements")) + "```\n\n" + table_stair;
  readme += "\n![staircase](staircase.png)\n";
  readme += "\n## Side-by-side comparison on the default tuning problem (comparison.json)\n\n" + table_cmp;
  readme += "\n![convergence](comparison_convergence.png)\n\n![responses](comparison_responses.png)\n";
  readme += "\n## Tracking laws tuned alike (controllers.json, docs/CONTROLLERS.md)\n\nThe paper's NL-PID and three "
            "baselines, each tuned with " + setup.options.method + ", budget " + std::to_string(setup.options.budget) +
            ", on the problem above:\n\n" + table_ctl + "\n![controllers](controllers.png)\n";
  readme += "\n## Tuning a robot that is not the paper's (own_robot/)\n\n`ddtune tune` on "
            "experiments/robots/example_heavy.json (robot and motor only), default method and budget:\n\n" +
            table_own + "\n![own robot](own_robot.png)\n";
  readme += "\n## Sensitivity at the paper's gains (sensitivity.json, docs/SENSITIVITY.md)\n\n" + table_sens;
  readme += "\n![tornado](sensitivity_tornado.png)\n\n![sweeps](sensitivity_sweeps.png)\n\n"
            "![sobol](sensitivity_sobol.png)\n\n![robustness](sensitivity_robustness.png)\n";
  readme += "\n## All of the above on one page\n\n[report.html](report.html), written by the same code as `ddtune "
            "report` (docs/REPORT.md); a screenshot: [report.png](report.png) (README, \"ddtune report\").\n";
  write_file_atomic(out / "README.md", readme);
  progress("report: %s", (out / "report.html").string().c_str());
  const ReportResult report = write_report(
      out, "--out",
      ReportOptions{!o.no_plots, "by ddtune reproduce (no date, so that results/ changes only when its numbers do)"});
  progress("report: %zu sections, %d figures", report.sections.size(), report.figures);
  set.commit();
  progress("done: %s", (out / "README.md").string().c_str());
  return 0;
}

}  // namespace ddtune

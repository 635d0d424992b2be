// `ddtune compare` and `ddtune staircase`.
#include <cstdio>

#include "experiments/cli/commands.h"
#include "experiments/config/run_limits.h"
#include "experiments/io/interrupt.h"
#include "experiments/io/journal_run.h"
#include "experiments/io/output.h"
#include "experiments/io/output_set.h"
#include "experiments/report/reports.h"
#include "experiments/studies/comparison.h"
#include "experiments/studies/controller_compare.h"
#include "experiments/studies/simulate.h"
#include "experiments/studies/verdict.h"

namespace ddtune {

namespace {
struct CompareOpts : CommonOptions {
  TuneOverrides overrides;
  std::string controllers;  ///< compare --controllers LIST
};

struct StaircaseOpts : CompareOpts {
  long per_step = 40;
  bool literal = false;
  int sweeps = 4;
};


void print_outcome(const char* label, const nlohmann::ordered_json& j) {
  std::fprintf(stderr, "%s: requirements (%s):\n%s", label,
               j.at("requirements_pass").get<bool>() ? "all pass" : "SOME FAIL",
               requirements_table(j.at("requirements")).c_str());
}
int run_controllers(const CompareOpts& o, const EvalContext& ctx) {
  const std::vector<ControlLaw> laws = parse_controller_list(o.controllers, "--controllers");
  if (o.overrides.resume) throw ConfigError("--resume", "compare --controllers keeps no journal; run it again instead");
  const Config cfg = load_tuning_config(o.config);
  TuningSetup setup = parse_tuning(cfg);
  apply_overrides(setup, o.overrides);
  setup.options.context = ctx;
  OutputSet out(o.out, "--out");
  for (const std::string& w : setup.warnings) std::fprintf(stderr, "compare: warning: %s\n", w.c_str());
  std::fprintf(stderr, "compare: %zu controllers, each tuned with %s, budget %ld, in parallel\n", laws.size(),
               setup.options.method.c_str(), setup.options.budget);
  const auto j = run_controller_comparison(cfg, setup, laws, out.staging(), o.no_plots);
  if (o.report) write_run_report(out, "compare", !o.no_plots);
  out.commit();
  for (const auto& c : j.at("controllers")) {
    std::string rms;
    for (const auto& s : c.at("per_scenario"))
      rms += " " + s.at("scenario").get<std::string>() + " " +
             (s.at("rms_error").is_number() ? format_double(s.at("rms_error").get<double>()) : std::string("-"));
    std::fprintf(stderr, "compare: %-9s cost %10.5g  requirements %s  peak V %5.2f  saturation %.3f  RMS [m]%s\n",
                 c.at("law").get<std::string>().c_str(), c.at("cost").get<double>(),
                 c.at("requirements_pass").get<bool>() ? "pass" : "FAIL", c.at("peak_voltage").get<double>(),
                 c.at("worst_saturation_fraction").get<double>(), rms.c_str());
  }
  long passing = 0;
  for (const auto& c : j.at("controllers")) passing += c.at("requirements_pass").get<bool>();
  print_verdict("compare", "NOT judged fit to deploy: " + std::to_string(passing) + " of " + std::to_string(j.at("controllers").size()) +
                               " controllers pass the requirements on the model; no margins were checked (tune one "
                               "controller to judge it for the robot's deployment)");
  return 0;
}

int run_compare(const CompareOpts& o, const EvalContext& ctx) {
  if (!o.controllers.empty()) return run_controllers(o, ctx);
  const Config cfg = load_tuning_config(o.config);
  TuningSetup setup = parse_tuning(cfg);
  apply_overrides(setup, o.overrides, &setup.methods);
  OutputSet out(o.out, "--out");
  CommandJournal journal(out, "compare", cfg, setup, o.overrides.resume, nlohmann::json(setup.methods).dump());
  setup.options.context = journal.context(ctx);
  for (const std::string& w : setup.warnings) std::fprintf(stderr, "compare: warning: %s\n", w.c_str());
  std::fprintf(stderr, "compare: %zu methods + start gains + staircase, budget %ld each, in parallel\n",
               setup.methods.size(), setup.options.budget);
  // Every method's evaluations add up: the budget times the methods, plus the staircase's.
  CommandMonitor monitor("compare", 0, o.quiet);
  setup.options.monitor = monitor.monitor();
  const auto j = run_comparison(cfg, setup, out.staging(), o.no_plots, "start");
  monitor.end_search();
  if (o.report) write_run_report(out, "compare", !o.no_plots);
  out.commit();
  for (const auto& m : j.at("methods"))
    std::fprintf(stderr, "compare: %-12s cost %10.5g  evaluations %5ld  wall %6.2f s  requirements %s\n",
                 m.at("method").get<std::string>().c_str(), m.at("cost").get<double>(),
                 m.at("evaluations").get<long>(), m.at("wall_time_s").get<double>(),
                 m.at("requirements_pass").get<bool>() ? "pass" : "FAIL");
  print_verdict("compare", j.at("verdict").at("text").get<std::string>());
  return monitor.finish(j.value("interrupted", false));
}

int run_staircase_command(const StaircaseOpts& o, const EvalContext& ctx) {
  const Config cfg = load_tuning_config(o.config);
  check_staircase_steps(cfg.scenario.sim);
  TuningSetup setup = parse_tuning(cfg);
  TuneOverrides ov = o.overrides;
  if (ov.budget && *ov.budget < 1) throw ConfigError("--budget", "must be >= 1");
  const std::optional<long> budget = ov.budget;
  ov.budget.reset();  // the staircase's budget is a cap on all its steps, not a method's budget
  const std::vector<std::string> none;
  apply_overrides(setup, ov, &none);
  OutputSet out(o.out, "--out");
  CommandJournal journal(out, "staircase", cfg, setup, ov.resume,
                         "per_step " + std::to_string(o.per_step) + " literal " + std::to_string(o.literal) +
                             " sweeps " + std::to_string(o.sweeps) + " cap " + std::to_string(budget.value_or(0)));
  StaircaseOptions opt;
  opt.budget_per_step = o.per_step;
  opt.seed = setup.options.seed;
  opt.literal = o.literal;
  opt.max_sweeps = o.sweeps;
  opt.budget = budget.value_or(0);
  opt.context = journal.context(ctx);
  CommandMonitor monitor("staircase", 0, o.quiet);
  opt.monitor = monitor.monitor();
  if (!o.quiet)
    opt.on_step = [](const StaircaseStep& s) {
      std::fprintf(stderr, "staircase: sweep %d step %d done: cost %.5g -> %.5g, %ld evaluations%s%s\n", s.sweep,
                   s.number, s.cost_before, s.cost_after, s.evaluations, s.accepted_because.empty() ? "" : "; accepted: ",
                   s.accepted_because.c_str());
    };
  std::fprintf(stderr, "staircase: %s, %ld evaluations per step%s\n",
               opt.literal ? "the paper's one pass (literal)" : "guarded sweeps", opt.budget_per_step,
               opt.budget > 0 ? (", " + std::to_string(opt.budget) + " in all at most").c_str() : "");
  const auto j = write_staircase(cfg, setup, opt, out.staging(), o.no_plots);
  monitor.end_search();
  if (o.report) write_run_report(out, "staircase", !o.no_plots);
  out.commit();
  for (const auto& s : j.at("steps")) {
    std::fprintf(stderr, "staircase: sweep %d step %d %-40s cost %.5g -> %.5g\n", s.at("sweep").get<int>(),
                 s.at("step").get<int>(), s.at("title").get<std::string>().c_str(),
                 s.at("cost_before").get<double>(), s.at("cost_after").get<double>());
    if (s.contains("accepted_because"))
      std::fprintf(stderr, "staircase:   accepted: %s\n", s.at("accepted_because").get<std::string>().c_str());
  }
  std::fprintf(stderr, "staircase: combined cost %.6g at the start gains, %.6g at the final gains\n",
               j.at("start_cost").get<double>(), j.at("final_cost").get<double>());
  print_outcome("staircase", j);
  print_verdict("staircase", j.at("verdict").at("text").get<std::string>());
  return monitor.finish(j.value("interrupted", false), j.value("evaluations", -1L));
}

}  // namespace

void register_compare(CLI::App& app, Commands& cmds) {
  auto o = std::make_shared<CompareOpts>();
  auto* sub = register_tuning_command(app, cmds, "compare",
                                      "Compare the config's start gains, the automated staircase and each optimiser "
                                      "(tuning.methods) on one combined cost and budget, each checked against the "
                                      "requirements; write comparison.json and figures",
                                      {}, o, run_compare, false);
  sub->add_option("--controllers", o->controllers,
                  "compare tracking laws instead of optimisers: a comma-separated list of nlpid, kanayama, samson, "
                  "fblin, each tuned with tuning.method and the budget on the same problem (docs/CONTROLLERS.md); "
                  "writes controllers.json, controllers.csv and controllers.png");
  auto so = std::make_shared<StaircaseOpts>();
  auto* st = register_tuning_command(app, cmds, "staircase",
                                     "Run the paper's six-step tuning procedure, automated (docs/TUNING.md): guarded "
                                     "sweeps until no step improves, or --literal for the paper's one pass; write "
                                     "staircase.json and staircase.png",
                                     {}, so, run_staircase_command, false);
  st->add_option("--budget-per-step", so->per_step, "evaluations per one-gain step (step 6 gets twice this)")
      ->capture_default_str()
      ->check(CLI::Range(4L, 100000L));
  st->add_option("--max-sweeps", so->sweeps, "six-step sweeps at most")->capture_default_str()->check(CLI::Range(1, 100));
  st->add_flag("--literal", so->literal,
               "the paper's procedure as printed: one pass, each step judged by its own criterion only");
}

}  // namespace ddtune
